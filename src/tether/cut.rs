//! A tether that breaks (`[[cut]]`): the part beyond the cut, its elements and its remote
//! unit, leaves as one free rigid body. It keeps their mass, their centre of mass and its
//! velocity, their angular momentum about that centre and their energy; it is propagated
//! ballistically in the Encke frame (the differential solar gravity on its centre of mass,
//! nothing else: no E-sail force, no gravity-gradient torque), outside the implicit system.
//! What the departed part does inside itself (its rotation, its vibration) is not modelled:
//! its angular momentum about its own centre stays what it was at the cut, and its internal
//! energy (kinetic about the centre, strain, the tidal share of its potential) too.

use super::Tether;
use super::element::{self, Dofs, Geometry};
use crate::force::gravity::Orbit;
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// Longest substep (s) of the ballistic propagation with gravity on: the differential
/// gravity changes over the orbit's period (a year at 1 AU), so a 100 s velocity-Verlet
/// step is exact far below the resolution of the stored positions.
const MAX_SUBSTEP_S: f64 = 100.0;

/// The departed outer part of a cut tether, as one rigid body.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Departed {
    /// The tether it came from (from 0).
    pub tether: usize,
    /// Its mass (kg): the elements beyond the cut and the remote unit.
    pub mass: f64,
    /// Its centre of mass and that centre's velocity at `t`, in the Encke frame (G axes, m and
    /// m/s, relative to the current reference).
    #[serde(with = "triple")]
    pub position: Vector3<f64>,
    #[serde(with = "triple")]
    pub velocity: Vector3<f64>,
    /// The time of `position` and `velocity` (s).
    pub t: f64,
    /// Its angular momentum about its centre of mass (G axes, kg m^2/s), constant.
    #[serde(with = "triple")]
    pub spin: Vector3<f64>,
    /// Its energy beyond that of a point mass at its centre (J), constant: kinetic about the
    /// centre, strain, and the gravity potential less the centre's.
    pub internal_energy: f64,
}

/// A vector as `[x, y, z]` in a checkpoint.
mod triple {
    use nalgebra::Vector3;
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    pub fn serialize<S: Serializer>(v: &Vector3<f64>, s: S) -> Result<S::Ok, S::Error> {
        [v.x, v.y, v.z].serialize(s)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vector3<f64>, D::Error> {
        <[f64; 3]>::deserialize(d).map(Vector3::from)
    }
}

fn v3(s: &[f64]) -> Vector3<f64> {
    Vector3::new(s[0], s[1], s[2])
}

impl Departed {
    /// The body made of the nodes `k..` of `tether` (state `z` from `at`, its node 0; 8 per
    /// node) and its remote unit, at time `t`: its mass, centre, momentum, angular momentum
    /// about that centre and energy are those of the parts, to round-off.
    pub fn from_nodes(
        j: usize,
        tether: &Tether,
        z: &[f64],
        at: usize,
        k: usize,
        t: f64,
        orbit: &Orbit,
    ) -> Self {
        let node = |i: usize| at + 8 * i;
        let ne = tether.elements();
        let element_dofs = |e: usize| {
            let a = node(e);
            let q = Dofs::from_fn(|i, _| if i < 4 { z[a + i] } else { z[a + 4 + i] });
            let v = Dofs::from_fn(|i, _| if i < 4 { z[a + 4 + i] } else { z[a + 8 + i] });
            (q, v)
        };
        let (xn, vn) = (v3(&z[node(ne)..]), v3(&z[node(ne) + 4..]));
        let m_tip = tether.tip_mass;
        let mut mass = m_tip;
        let mut first = xn * m_tip;
        let mut momentum = vn * m_tip;
        for e in k..ne {
            let (q, v) = element_dofs(e);
            let g = Geometry::new(&q);
            let m = tether.section.mu * g.ell;
            mass += m;
            first += (g.xa + g.xb) * (0.5 * m);
            momentum += element::momenta(&tether.section, &q, &v, &Vector3::zeros()).0;
        }
        let (x, v) = (first / mass, momentum / mass);
        let o_r = orbit.reference(t);
        let mut spin = (xn - x).cross(&vn) * m_tip;
        let mut energy = 0.5 * m_tip * vn.norm_squared() + m_tip * orbit.potential(&o_r, &xn);
        for e in k..ne {
            let (q, dq) = element_dofs(e);
            let g = Geometry::new(&q);
            spin += element::momenta(&tether.section, &q, &dq, &x).1;
            energy += element::kinetic_energy(&tether.section, &q, &dq)
                + element::strain_energy(&tether.section, &g)
                + element::gravity_potential(&tether.section, &g, orbit, &o_r);
        }
        Self {
            tether: j,
            mass,
            position: x,
            velocity: v,
            t,
            spin,
            internal_energy: energy
                - 0.5 * mass * v.norm_squared()
                - mass * orbit.potential(&o_r, &x),
        }
    }

    /// Propagate to `t`: a straight line without gravity, velocity-Verlet substeps of at most
    /// `MAX_SUBSTEP_S` in the differential gravity with it.
    pub fn advance(&mut self, orbit: &Orbit, t: f64) {
        let span = t - self.t;
        if span <= 0.0 {
            return;
        }
        if !orbit.gravity {
            self.position += self.velocity * span;
        } else {
            let n = (span / MAX_SUBSTEP_S).ceil().max(1.0);
            let h = span / n;
            let acc = |t: f64, x: &Vector3<f64>| orbit.differential(&orbit.reference(t), x);
            let mut a = acc(self.t, &self.position);
            for i in 0..n as usize {
                let ti = self.t + (i + 1) as f64 * h;
                let half = self.velocity + a * (0.5 * h);
                self.position += half * h;
                a = acc(ti, &self.position);
                self.velocity = half + a * (0.5 * h);
            }
        }
        self.t = t;
    }

    /// Linear momentum and angular momentum about `c` (G axes).
    pub fn momenta(&self, c: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
        let p = self.velocity * self.mass;
        (p, self.spin + (self.position - c).cross(&p))
    }

    /// Kinetic plus internal energy, plus the differential-gravity potential of its centre
    /// (J), at the reference point `o_r`.
    pub fn energy(&self, orbit: &Orbit, o_r: &Vector3<f64>) -> f64 {
        0.5 * self.mass * self.velocity.norm_squared()
            + self.internal_energy
            + self.mass * orbit.potential(o_r, &self.position)
    }
}
