//! The paper's figures (Figs. 4-14) drawn from the CSV outputs of the runs.
