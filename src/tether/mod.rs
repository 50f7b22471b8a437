//! Tethers: the NPFEM-ALE element, and each tether's mesh, drum and remote unit.

pub mod element;
pub mod split;

use element::Section;
use nalgebra::Vector3;

/// The drum of one tether: its pay-out history, in closed form so that every stage time gets
/// the exact prescribed material coordinate `p_pre(t) = p_1(0) - (paid-out length)(t)`.
#[derive(Debug, Clone, Copy, serde::Serialize, serde::Deserialize)]
pub struct Drum {
    /// Reel-out speed now (m/s); 0 once jammed.
    pub speed: f64,
    paid_ref: f64,
    t_ref: f64,
}

impl Drum {
    pub fn new(speed: f64) -> Self {
        Self {
            speed,
            paid_ref: 0.0,
            t_ref: 0.0,
        }
    }

    /// Length paid out since t = 0.
    pub fn paid(&self, t: f64) -> f64 {
        self.paid_ref + self.speed * (t - self.t_ref)
    }

    /// Stop the drum at time `t` (a jam).
    pub fn stop(&mut self, t: f64) {
        self.paid_ref = self.paid(t);
        self.t_ref = t;
        self.speed = 0.0;
    }
}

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
    /// Tangential thrust on the remote unit along `y'_j` (N); 0 once jammed.
    pub thrust: f64,
    /// `L_s,j`: length of an element split off the drum element.
    pub split_length: f64,
    /// `L_max,j`: the drum element splits once it is at least this long.
    pub max_length: f64,
    pub split: bool,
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
