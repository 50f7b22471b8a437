//! Derived outputs (MODEL.md section 10): libration angles, tensions, remote-unit spin,
//! drum force, hub rates and attitude, energy, momenta and constraint residuals.

use crate::hub::{self, attitude};
use crate::system::{Model, Power};
use crate::tether::element::{self, Dofs, Geometry};
use nalgebra::{Matrix3, Vector3};

#[derive(Debug, Clone, Default)]
pub struct TetherObs {
    /// Deployed (unstretched) length `p_N - p_1`.
    pub length: f64,
    pub elements: usize,
    /// In-plane libration angle (rad), positive in the spin direction.
    pub alpha: f64,
    /// Out-of-plane libration angle (rad).
    pub beta: f64,
    /// Tension of the drum element (hub side) and of the element at the remote unit.
    pub tension_hub: f64,
    pub tension_tip: f64,
    /// Spin rate of the remote unit about the spin axis (rad/s).
    pub ru_spin: f64,
    /// `lambda_2`, the force the drum holds (paper's sign).
    pub drum_force: f64,
    /// Thrust applied to the remote unit over the last step (N, along `+y'`).
    pub thrust: f64,
    /// Velocity of the remote unit in the Encke frame (G axes, m/s).
    pub ru_velocity: Vector3<f64>,
}

#[derive(Debug, Clone, Default)]
pub struct Observation {
    pub t: f64,
    /// Body rate (rad/s).
    pub omega: Vector3<f64>,
    /// Euler angles roll, pitch, yaw (rad, yaw unwrapped).
    pub euler: Vector3<f64>,
    /// Hub centre position and velocity in the Encke frame: G axes, relative to the case's
    /// reference orbit point (m, m/s), also after a rectification.
    pub hub_position: Vector3<f64>,
    pub hub_velocity: Vector3<f64>,
    pub tethers: Vec<TetherObs>,
    /// Kinetic + elastic strain energy, plus the differential-gravity potential with gravity
    /// on (J).
    pub energy: f64,
    /// The Jacobi integral `E - n L_n` (J): `n` the reference orbit's rate (0 without
    /// gravity), `L_n` the angular momentum about the Encke origin along the orbit normal.
    /// What a closed system conserves with gravity on.
    pub jacobi: f64,
    /// Total linear momentum (G axes) and angular momentum about the system's centre of mass.
    pub momentum: Vector3<f64>,
    pub angular_momentum: Vector3<f64>,
    /// `|C_1|` over all anchors (m) and `|C_2, C_3|` over all material coordinates (m).
    pub anchor_residual: f64,
    pub material_residual: f64,
    /// With the E-sail force on (`[esail]`); none when off.
    pub esail: Option<EsailObs>,
    /// Per tether, whether it has been cut, where the case has `[[cut]]`s (filled in by the
    /// run); none otherwise.
    pub cut: Option<Vec<bool>>,
}

/// The E-sail force at an observation.
#[derive(Debug, Clone, Default)]
pub struct EsailObs {
    /// The total force on the sail (G axes, N) and its torque about the system's centre of
    /// mass (G axes, N m).
    pub force: Vector3<f64>,
    pub torque: Vector3<f64>,
    /// Per tether: its voltage after the ramp (V) and the magnitude of its force (N).
    pub voltage: Vec<f64>,
    pub tether_force: Vec<f64>,
    /// Angles from the Sun line (through the case's reference point) of the spin axis and of
    /// the total force (rad).
    pub sun_angle: f64,
    pub thrust_angle: f64,
    /// The work done since t = 0 (J) by the E-sail loads, the thrusters and the hub's control
    /// torque (trapezoids of their power over the steps; filled in by the run, zero here).
    pub work: Power,
}

impl Observation {
    pub fn constraint_residual(&self) -> f64 {
        self.anchor_residual.hypot(self.material_residual)
    }
}

fn v3(s: &[f64]) -> Vector3<f64> {
    Vector3::new(s[0], s[1], s[2])
}

fn element_dofs(z: &[f64], a: usize) -> (Dofs<f64>, Dofs<f64>) {
    let q = Dofs::from_fn(|i, _| if i < 4 { z[a + i] } else { z[a + 4 + i] });
    let v = Dofs::from_fn(|i, _| if i < 4 { z[a + 4 + i] } else { z[a + 8 + i] });
    (q, v)
}

/// Libration angles `(alpha, beta)` of tether `j`: the virtual straight tether from the drum
/// node to the remote unit, in the tether's anchor frame (MODEL.md section 10).
pub fn libration(model: &Model, z: &[f64], j: usize) -> (f64, f64) {
    libration_in(model, z, j, &attitude(&v3(&z[hub::ATT..])))
}

/// The virtual straight tether `j` from the drum node to the remote unit in its anchor frame
/// (radial, spin direction, spin axis): what the libration angles are taken from.
fn chord_in(model: &Model, z: &[f64], j: usize, tb2g: &Matrix3<f64>) -> Vector3<f64> {
    let tether = &model.tethers[j];
    let x1 = v3(&z[model.node(j, 0)..]);
    let xn = v3(&z[model.node(j, tether.elements())..]);
    let rb = tb2g.transpose() * (xn - x1);
    Vector3::new(
        rb.dot(&tether.radial),
        rb.dot(&tether.spin_direction()),
        rb.z,
    )
}

/// `chord_in` of every tether into `out` (the hub attitude computed once).
pub fn chords_into(model: &Model, z: &[f64], out: &mut Vec<Vector3<f64>>) {
    let tb2g = attitude(&v3(&z[hub::ATT..]));
    out.clear();
    out.extend((0..model.tethers.len()).map(|j| chord_in(model, z, j, &tb2g)));
}

/// The libration angles `(alpha, beta)` of a chord.
pub fn chord_angles(c: &Vector3<f64>) -> (f64, f64) {
    let (rx, ry, rz) = (c.x, c.y, c.z);
    (ry.atan2(rx), rz.atan2(rx.hypot(ry)))
}

/// Whether a chord's angles may reach past 90 deg: false only where both lie at least about
/// 1e-8 rad inside (`alpha` needs `rx < 0`, `beta` never passes 90 deg), so that the
/// arctangents of a step are taken only near a wrap.
pub fn chord_may_wrap(c: &Vector3<f64>) -> bool {
    let (rx, ry, rz) = (c.x, c.y, c.z);
    !(rx > 1e-8 * ry.abs() && rz.abs() < 1e8 * (rx.abs() + ry.abs()))
}

fn libration_in(model: &Model, z: &[f64], j: usize, tb2g: &Matrix3<f64>) -> (f64, f64) {
    chord_angles(&chord_in(model, z, j, tb2g))
}

/// `(alpha, d alpha / dt)` of tether `j`: the rate from `r_b = T_g2b (x_N - x_1)`,
/// `d r_b / dt = T_g2b (v_N - v_1) - omega x r_b` (`omega` the body rate).
pub fn in_plane_angle_and_rate(model: &Model, z: &[f64], j: usize) -> (f64, f64) {
    let tether = &model.tethers[j];
    let g2b = attitude(&v3(&z[hub::ATT..])).transpose();
    let omega = v3(&z[hub::RATE..]);
    let (b1, bn) = (model.node(j, 0), model.node(j, tether.elements()));
    let rb = g2b * (v3(&z[bn..]) - v3(&z[b1..]));
    let rb_dot = g2b * (v3(&z[bn + 4..]) - v3(&z[b1 + 4..])) - omega.cross(&rb);
    let (x, y) = (rb.dot(&tether.radial), rb.dot(&tether.spin_direction()));
    let (xd, yd) = (
        rb_dot.dot(&tether.radial),
        rb_dot.dot(&tether.spin_direction()),
    );
    (y.atan2(x), (x * yd - y * xd) / (x * x + y * y))
}

/// The sail's centre of mass and its velocity, relative to the current reference (G axes, m
/// and m/s): what a rectification re-bases the reference on. The sail is the hub and what is
/// attached to it; the bodies that left at cuts are not, since the reference follows the sail
/// to keep its positions small ([`Model::centre_of_mass`] is the whole system's).
pub fn centre_of_mass(model: &Model, t: f64, z: &[f64]) -> (Vector3<f64>, Vector3<f64>) {
    let m_hub = model.hub_mass(t);
    let mut mass = m_hub;
    let mut first = v3(&z[hub::POS..]) * m_hub;
    let mut momentum = v3(&z[hub::VEL..]) * m_hub;
    let origin = Vector3::zeros();
    for (j, tether) in model.tethers.iter().enumerate() {
        for e in 0..tether.elements() {
            let (q, v) = element_dofs(z, model.node(j, e));
            let g = Geometry::new(&q);
            let m = tether.section.mu * g.ell;
            mass += m;
            first += (g.xa + g.xb) * (0.5 * m);
            momentum += element::momenta(&tether.section, &q, &v, &origin).0;
        }
        let bn = model.node(j, tether.elements());
        mass += tether.tip_mass;
        first += v3(&z[bn..]) * tether.tip_mass;
        momentum += v3(&z[bn + 4..]) * tether.tip_mass;
    }
    (first / mass, momentum / mass)
}

/// Observe state `z` at time `t`; `lam` are multipliers for the drum force (e.g. the mean of a
/// step's stage multipliers), or empty.
pub fn observe(model: &Model, t: f64, z: &[f64], lam: &[f64]) -> Observation {
    let xs = v3(&z[hub::POS..]);
    let vs = v3(&z[hub::VEL..]);
    let att = v3(&z[hub::ATT..]);
    let rate = v3(&z[hub::RATE..]);
    let tb2g = attitude(&att);
    let spin_axis = tb2g.column(2).into_owned();
    let m_hub = model.hub_mass(t);
    let inertia = model.hub_inertia(t);

    // Angular momentum is taken about the centre of mass.
    let cm = model.centre_of_mass(t, z);
    let (mut momentum, ang) = model.momenta(t, z, &cm);

    let o_r = model.orbit.reference(t);
    let mut energy = 0.5 * m_hub * vs.norm_squared()
        + 0.5 * rate.dot(&rate.component_mul(&inertia))
        + m_hub * model.orbit.potential(&o_r, &xs);
    if !model.control.enabled {
        // The gravity-gradient torque acts only then (system.rs); this is its potential.
        energy += model
            .orbit
            .gradient_potential(&o_r, &xs, &tb2g.transpose(), &inertia);
    }
    let mut anchor_sq = 0.0;
    let mut material_sq = 0.0;
    for d in &model.departed {
        energy += d.energy(&model.orbit, &o_r);
    }
    let mut tethers = Vec::with_capacity(model.tethers.len());
    for (j, tether) in model.tethers.iter().enumerate() {
        let ne = tether.elements();
        let mut tensions = Vec::with_capacity(ne);
        for e in 0..ne {
            let (q, v) = element_dofs(z, model.node(j, e));
            let g = Geometry::new(&q);
            tensions.push(element::tension(&tether.section, &g, &v));
            energy += element::kinetic_energy(&tether.section, &q, &v)
                + element::strain_energy(&tether.section, &g)
                + element::gravity_potential(&tether.section, &g, &model.orbit, &o_r);
        }
        let b1 = model.node(j, 0);
        let bn = model.node(j, ne);
        let (x1, xn, vn) = (v3(&z[b1..]), v3(&z[bn..]), v3(&z[bn + 4..]));
        energy += 0.5 * tether.tip_mass * vn.norm_squared()
            + tether.tip_mass * model.orbit.potential(&o_r, &xn);

        let (alpha, beta) = libration(model, z, j);
        let r = xn - xs;
        let v = vn - vs;
        let r_perp = r - spin_axis * r.dot(&spin_axis);
        let ru_spin = r.cross(&v).dot(&spin_axis) / r_perp.norm_squared();

        let c1 = xs + tb2g * tether.anchor - x1;
        anchor_sq += c1.norm_squared();
        material_sq += (z[b1 + 3] - tether.p_drum(t)).powi(2);
        for i in 1..=ne {
            material_sq += (z[model.node(j, i) + 3] - tether.p_ref[i]).powi(2);
        }
        let lo = model.layout.lam_off[j];
        tethers.push(TetherObs {
            length: z[bn + 3] - z[b1 + 3],
            elements: ne,
            alpha,
            beta,
            tension_hub: tensions[0],
            tension_tip: tensions[ne - 1],
            ru_spin,
            drum_force: lam.get(lo + 3).copied().unwrap_or(f64::NAN),
            thrust: tether.thrust,
            ru_velocity: vn,
        });
    }
    let n = if model.orbit.gravity {
        model.orbit.rate()
    } else {
        0.0
    };
    // After a rectification the state is relative to another reference than the case's
    // orbit; the outputs stay relative to the case's, so that none of them jumps.
    let (mut xs, mut vs, mut cm, mut sun) = (xs, vs, cm, o_r);
    if let Some(shift) = model.orbit.case_offset(t) {
        let (dx, dv) = (shift.position, shift.velocity);
        let mass = m_hub
            + model
                .tethers
                .iter()
                .enumerate()
                .map(|(j, tether)| {
                    let (b1, bn) = (model.node(j, 0), model.node(j, tether.elements()));
                    tether.tip_mass + tether.section.mu * (z[bn + 3] - z[b1 + 3])
                })
                .sum::<f64>()
            + model.departed.iter().map(|d| d.mass).sum::<f64>();
        let o0 = model.orbit.case_path.position(model.orbit.mu, t);
        // Kinetic energy in the case's frame, and the differential potential about its
        // reference point: `U0(x + dx) = U(x) + U0(dx) - x.dg0(dx)` (`U0`, `dg0` about the
        // case's point), summed over the masses.
        energy += dv.dot(&momentum)
            + 0.5 * mass * dv.norm_squared()
            + mass * model.orbit.potential(&o0, &dx)
            - (cm * mass).dot(&model.orbit.differential(&o0, &dx));
        momentum += dv * mass;
        for ru in &mut tethers {
            ru.ru_velocity += dv;
        }
        (xs, vs, cm, sun) = (xs + dx, vs + dv, cm + dx, o0);
    }
    // About the Encke origin: L_cm + x_cm x P.
    let l_normal = ang.z + cm.cross(&momentum).z;
    Observation {
        jacobi: energy - n * l_normal,
        t,
        omega: rate,
        euler: att,
        hub_position: xs,
        hub_velocity: vs,
        tethers,
        energy,
        momentum,
        angular_momentum: ang,
        anchor_residual: anchor_sq.sqrt(),
        material_residual: material_sq.sqrt(),
        cut: None,
        esail: model.wind.as_ref().map(|wind| {
            let loads = model.esail_node_loads(t, z);
            let forces: Vec<Vector3<f64>> = loads.iter().map(|l| l.iter().sum()).collect();
            let force: Vector3<f64> = forces.iter().sum();
            let mut torque = Vector3::zeros();
            for (j, l) in loads.iter().enumerate() {
                for (i, q) in l.iter().enumerate() {
                    torque += (v3(&z[model.node(j, i)..]) - cm).cross(q);
                }
            }
            let sun = sun.normalize();
            EsailObs {
                force,
                torque,
                work: Power::default(),
                voltage: (0..wind.voltage.len())
                    .map(|j| wind.voltage[j] * wind.ramp(t) * model.voltage_factor(j, t))
                    .collect(),
                tether_force: forces.iter().map(|f| f.norm()).collect(),
                sun_angle: spin_axis.angle(&sun),
                thrust_angle: if force.norm() > 0.0 {
                    force.angle(&sun)
                } else {
                    0.0
                },
            }
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn wraps(c: &Vector3<f64>) -> bool {
        let (a, b) = chord_angles(c);
        a.abs() > std::f64::consts::FRAC_PI_2 || b.abs() > std::f64::consts::FRAC_PI_2
    }

    proptest! {
        /// The run loop takes a step's arctangents only where the filter lets a chord
        /// through: it must let every chord through whose angles pass 90 deg.
        #[test]
        fn a_chord_past_ninety_degrees_is_never_filtered_out(
            x in -1e3..1e3f64, y in -1e3..1e3f64, z in -1e3..1e3f64, scale in -12..12i32,
        ) {
            let c = Vector3::new(x, y, z) * 10f64.powi(scale);
            prop_assert!(chord_may_wrap(&c) || !wraps(&c));
        }
    }

    #[test]
    fn chords_on_the_edges_are_let_through_where_they_wrap() {
        let tiny = f64::MIN_POSITIVE * f64::EPSILON;
        let edges = [0.0, -0.0, tiny, -tiny, 1.0, -1.0, 1e300, -1e300, f64::NAN];
        for &x in &edges {
            for &y in &edges {
                for &z in &edges {
                    let c = Vector3::new(x, y, z);
                    assert!(chord_may_wrap(&c) || !wraps(&c), "{c:?}");
                }
            }
        }
        // A tether along the radial direction is filtered out; one pointing inwards is not.
        assert!(!chord_may_wrap(&Vector3::new(10.0, 1.0, 0.5)));
        assert!(chord_may_wrap(&Vector3::new(-10.0, 1.0, 0.5)));
    }
}
