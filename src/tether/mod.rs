//! Tethers: the NPFEM-ALE element, and each tether's mesh, drum, remote unit and thrust law.

pub mod cut;
pub mod drum;
pub mod element;
pub mod equilibrium;
pub mod merge;
pub mod split;
pub mod thrust;

pub use drum::{Drum, Reel};
use element::Section;
use nalgebra::Vector3;

/// One tether: fixed properties, its drum, and its mesh (nodes numbered from the drum).
#[derive(Debug, Clone)]
pub struct Tether {
    /// Anchor point in the body frame.
    pub anchor: Vector3<f64>,
    /// `x'_j`: unit vector from the hub axis to the anchor, in the spin plane (body frame).
    pub radial: Vector3<f64>,
    pub section: Section,
    /// Remote-unit (tip) mass.
    pub tip_mass: f64,
    /// Tangential thrust on the remote unit along `y'_j` (N) over the current step, as the
    /// thrust law commanded it at the step's start.
    pub thrust: f64,
    pub thrust_law: thrust::Law,
    /// How a split gives the new node its velocity.
    pub split_velocity: split::Velocity,
    /// `L_s,j`: length of an element split off the drum element.
    pub split_length: f64,
    /// `L_max,j`: the drum element splits once it is at least this long.
    pub max_length: f64,
    /// `L_min,j`: a drum element shorter than this merges into its neighbour (reeling in).
    pub min_length: f64,
    pub split: bool,
    /// `deployment.max_elements`: a split beyond it merges two elements first (`None`: no bound).
    pub max_elements: Option<usize>,
    /// What the drum runs (a jam's release starts it again).
    pub reel: Reel,
    pub drum: Drum,
    /// Material coordinate of every node: node 0 at t = 0, the normal nodes for all time.
    pub p_ref: Vec<f64>,
}

impl Tether {
    pub fn nodes(&self) -> usize {
        self.p_ref.len()
    }

    pub fn elements(&self) -> usize {
        self.p_ref.len() - 1
    }

    /// `y'_j = z'_j x x'_j`: direction of spin at the anchor (body frame).
    pub fn spin_direction(&self) -> Vector3<f64> {
        Vector3::z().cross(&self.radial)
    }

    /// Prescribed material coordinate of the drum node at time `t`.
    pub fn p_drum(&self, t: f64) -> f64 {
        self.p_ref[0] - self.drum.paid(t)
    }
}
