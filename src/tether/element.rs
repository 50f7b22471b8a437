//! The 2-node NPFEM-ALE tether element (MODEL.md section 4).
//!
//! Element DOFs `(x_a, p_a, x_b, p_b)`: node positions and material (unstretched arc-length)
//! coordinates. Because a material point's `xi` moves when `p_a, p_b` move, the element's
//! inertia couples positions and material coordinates through `P = [I, -d]`, `d = Delta / ell`.

use crate::force::gravity::Orbit;
use crate::scalar::{F64x4, Field};
use nalgebra::{SMatrix, SVector, Vector3};

pub type Dofs<T> = SVector<T, 8>;

/// Mass per unstretched length, axial stiffness and axial (Kelvin-Voigt) damping of a tether.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Section {
    /// `rho A` (kg/m).
    pub mu: f64,
    /// `E A` (N).
    pub ea: f64,
    /// `tether.axial_damping`: `c` (N s) when >= 0; when < 0, minus the fraction `zeta` of each
    /// element's critical axial damping as MoorDyn reckons it (its `BA/-zeta`,
    /// [`Self::damping_coefficient`]).
    pub damping: f64,
}

impl Section {
    /// A solid round wire of `diameter` (m), `density` (kg/m^3) and Young's modulus (Pa), with
    /// axial damping as [`Self::damping`] takes it.
    pub fn round_wire(diameter: f64, density: f64, youngs_modulus: f64, damping: f64) -> Self {
        let area = std::f64::consts::PI * diameter * diameter / 4.0;
        Self {
            mu: density * area,
            ea: youngs_modulus * area,
            damping,
        }
    }

    /// Kelvin-Voigt coefficient `c` (N s, tension per strain rate) of an element of unstretched
    /// length `ell`. For `damping = -zeta`: `c = zeta ell sqrt(EA mu)`, exactly what a negative
    /// `BA/-zeta` means in MoorDyn, so that a damping ratio carries over between the two.
    /// MoorDyn documents `BA = zeta (L/N) sqrt(EA w)` (docs/troubleshooting.rst, "Model
    /// Stability and Segment Damping": the segment mode in which adjacent nodes of mass
    /// `w L/N` move against each other, `c = 4 BA N/L`, `k = 4 EA N/L`), and MoorDyn-C's
    /// `Line::initialize` sets `c = -BAin * UnstrLen / N * sqrt(E * rho)` per area, applied as
    /// `Td = c A ldstr / l`, tension per strain rate as here. Every element, however long,
    /// gets the same damping ratio.
    pub fn damping_coefficient<T: Field>(&self, ell: T) -> T {
        if self.damping >= 0.0 {
            T::c(self.damping)
        } else {
            ell * T::c(-self.damping * (self.ea * self.mu).sqrt())
        }
    }

    /// Axial frequency `sqrt(2 EA / mu) / ell` (rad/s) of an element of unstretched length
    /// `ell` (lumped: a node of half the element's mass on its stiffness).
    pub fn axial_frequency(&self, ell: f64) -> f64 {
        self.axial_frequency_length() / ell
    }

    /// `sqrt(2 EA / mu)` (m/s): [`Self::axial_frequency`] times the element's length.
    pub fn axial_frequency_length(&self) -> f64 {
        (2.0 * self.ea / self.mu).sqrt()
    }

    /// The fraction of critical axial damping, in [`Self::damping_coefficient`]'s (MoorDyn's)
    /// terms, of an element of unstretched length `ell` (`ell > 0`).
    pub fn damping_ratio(&self, ell: f64) -> f64 {
        if self.damping >= 0.0 {
            self.damping / (ell * (self.ea * self.mu).sqrt())
        } else {
            -self.damping
        }
    }
}

/// Geometry of an element derived from its positions and material coordinates.
pub struct Geometry<T> {
    pub xa: Vector3<T>,
    pub xb: Vector3<T>,
    /// Unstretched length `p_b - p_a`.
    pub ell: T,
    /// `Delta / ell`.
    pub d: Vector3<T>,
    /// Current length `|Delta|`.
    pub len: T,
}

impl<T: Field> Geometry<T> {
    pub fn new(q: &Dofs<T>) -> Self {
        let xa = Vector3::new(q[0], q[1], q[2]);
        let xb = Vector3::new(q[4], q[5], q[6]);
        let ell = q[7] - q[3];
        let delta = xb - xa;
        let len = delta.dot(&delta).sqrt();
        Self {
            xa,
            xb,
            ell,
            d: delta / ell,
            len,
        }
    }

    pub fn strain(&self) -> T {
        self.len / self.ell - T::one()
    }

    /// `P^T w` for a 3-vector `w`: the generalised force on one node's `(x, p)`.
    fn pt(&self, w: &Vector3<T>) -> [T; 4] {
        [w[0], w[1], w[2], -self.d.dot(w)]
    }

    /// `P a` for one node's `(x, p)` rates or accelerations: the material-point part.
    fn p(&self, a: &[T]) -> Vector3<T> {
        Vector3::new(a[0], a[1], a[2]) - self.d * a[3]
    }
}

fn put<T: Field>(out: &mut Dofs<T>, node: usize, f: [T; 4]) {
    for (k, v) in f.into_iter().enumerate() {
        out[4 * node + k] += v;
    }
}

/// `M_e(q) a`, the consistent mass matrix times the element accelerations.
pub fn inertia<T: Field>(s: &Section, g: &Geometry<T>, a: &Dofs<T>) -> Dofs<T> {
    let m = g.ell * T::c(s.mu);
    let (pa, pb) = (g.p(&a.as_slice()[0..4]), g.p(&a.as_slice()[4..8]));
    let wa = (pa * T::c(1.0 / 3.0) + pb * T::c(1.0 / 6.0)) * m;
    let wb = (pa * T::c(1.0 / 6.0) + pb * T::c(1.0 / 3.0)) * m;
    let mut out = Dofs::zeros();
    put(&mut out, 0, g.pt(&wa));
    put(&mut out, 1, g.pt(&wb));
    out
}

/// The consistent mass matrix `M_e = mu ell [[1/3, 1/6], [1/6, 1/3]] (x) P^T P`.
pub fn mass_matrix(s: &Section, q: &Dofs<f64>) -> SMatrix<f64, 8, 8> {
    let g = Geometry::new(q);
    let mut pp = SMatrix::<f64, 4, 4>::identity();
    for i in 0..3 {
        pp[(i, 3)] = -g.d[i];
        pp[(3, i)] = -g.d[i];
    }
    pp[(3, 3)] = g.d.norm_squared();
    let m = s.mu * g.ell;
    let mut out = SMatrix::<f64, 8, 8>::zeros();
    for (a, b, w) in [
        (0, 0, 1.0 / 3.0),
        (0, 1, 1.0 / 6.0),
        (1, 0, 1.0 / 6.0),
        (1, 1, 1.0 / 3.0),
    ] {
        out.fixed_view_mut::<4, 4>(4 * a, 4 * b)
            .copy_from(&(pp * (m * w)));
    }
    out
}

/// `d_dot = (u_b - u_a) / ell`, with `u = x_dot - d p_dot`.
pub fn d_dot<T: Field>(g: &Geometry<T>, v: &Dofs<T>) -> Vector3<T> {
    (g.p(&v.as_slice()[4..8]) - g.p(&v.as_slice()[0..4])) / g.ell
}

/// ALE transport force `F_p` (the part of the material acceleration not in `N_e Xdd_e`).
pub fn transport<T: Field>(s: &Section, g: &Geometry<T>, v: &Dofs<T>) -> Dofs<T> {
    let dd = d_dot(g, v);
    let m = g.ell * T::c(-2.0 * s.mu);
    let (dpa, dpb) = (v[3], v[7]);
    let sa = m * (dpa * T::c(1.0 / 3.0) + dpb * T::c(1.0 / 6.0));
    let sb = m * (dpa * T::c(1.0 / 6.0) + dpb * T::c(1.0 / 3.0));
    let mut out = Dofs::zeros();
    put(&mut out, 0, g.pt(&(dd * sa)));
    put(&mut out, 1, g.pt(&(dd * sb)));
    out
}

/// Elastic part of the tension, `EA eps`, zero when slack (no compressive stiffness).
pub fn elastic_tension<T: Field>(s: &Section, g: &Geometry<T>) -> T {
    let eps = g.strain();
    eps.if_positive(eps * T::c(s.ea), T::zero())
}

/// Material strain rate `deps/dt = (d . d_dot) / |d|` (uniform in the element; `v` are the
/// nodal rates `(x_dot, p_dot)`, so it is the rate at fixed material points, not at nodes).
pub fn strain_rate<T: Field>(g: &Geometry<T>, v: &Dofs<T>) -> T {
    g.d.dot(&d_dot(g, v)) * g.ell / g.len
}

/// Strain over which the damping tension engages, from zero at `eps = 0` to all of
/// `c deps/dt` at this strain (linearly). Without it the tension of an element going taut
/// jumps from 0 to `c deps/dt`: the stage equations then need not have a solution, and Newton
/// cycled at every step size down to `dt / 64` (4 x 100 unstretched elements at 0.8 of
/// critical, t = 21.2 s). 1e-7 is 3e-5 N on the paper's tether (EA = 300 N), far below the
/// strain of any tether the spin keeps taut (4e-6 at 10 m in case A), so taut elements damp
/// as Kelvin-Voigt elements.
pub const DAMPING_ONSET_STRAIN: f64 = 1e-7;

/// Damping part of the tension, `T - EA eps` with `T = max(0, EA eps + c r deps/dt)` while
/// taut (`eps > 0`) and `T = 0` while slack: a slack element carries no force, and the
/// damping may relax a taut element's tension to zero but never make it compressive. `r =
/// min(1, eps / DAMPING_ONSET_STRAIN)` makes `T` continuous where an element goes taut.
pub fn viscous_tension<T: Field>(s: &Section, g: &Geometry<T>, v: &Dofs<T>) -> T {
    if s.damping == 0.0 {
        return T::zero();
    }
    let eps = g.strain();
    let td = s.damping_coefficient(g.ell) * strain_rate(g, v);
    let onset = T::c(DAMPING_ONSET_STRAIN);
    let td = eps.if_less(onset, td * (eps / onset), td);
    let floor = -(eps * T::c(s.ea));
    eps.if_positive(td.if_less(floor, floor, td), T::zero())
}

/// Axial tension `T` (elastic plus damping), never compressive.
pub fn tension<T: Field>(s: &Section, g: &Geometry<T>, v: &Dofs<T>) -> T {
    elastic_tension(s, g) + viscous_tension(s, g, v)
}

/// Elastic force `F_e = -dU/dX_e`, `U = EA ell eps^2 / 2` while taut.
pub fn elastic<T: Field>(s: &Section, g: &Geometry<T>) -> Dofs<T> {
    let t = elastic_tension(s, g);
    let e = (g.xb - g.xa) / g.len;
    let axial = t * (T::one() + g.strain() * T::c(0.5));
    let mut out = Dofs::zeros();
    put(&mut out, 0, [e[0] * t, e[1] * t, e[2] * t, -axial]);
    put(&mut out, 1, [-e[0] * t, -e[1] * t, -e[2] * t, axial]);
    out
}

/// Internal force of the element: the elastic force plus the Kelvin-Voigt damping force,
/// the virtual work `-ell T_d delta eps` of the damping tension `T_d` ([`viscous_tension`];
/// `d eps / d x_b = e / ell`, `d eps / d p_b = -(1 + eps) / ell`). The damping dissipates
/// `ell T_d deps/dt >= 0` (`c ell (deps/dt)^2` while it does not clamp). Written with the
/// total tension `T`, so that a clamped element (`T = 0`) carries exactly no axial force.
pub fn internal<T: Field>(s: &Section, g: &Geometry<T>, v: &Dofs<T>) -> Dofs<T> {
    if s.damping == 0.0 {
        return elastic(s, g);
    }
    let te = elastic_tension(s, g);
    let t = te + viscous_tension(s, g, v);
    let e = (g.xb - g.xa) / g.len;
    let eps = g.strain();
    // Elastic: T_e (1 + eps / 2); damping: T_d (1 + eps).
    let axial = t * (T::one() + eps) - te * eps * T::c(0.5);
    let mut out = Dofs::zeros();
    put(&mut out, 0, [e[0] * t, e[1] * t, e[2] * t, -axial]);
    put(&mut out, 1, [-e[0] * t, -e[1] * t, -e[2] * t, axial]);
    out
}

/// Elastic strain energy of the element.
pub fn strain_energy(s: &Section, g: &Geometry<f64>) -> f64 {
    let eps = g.strain().max(0.0);
    0.5 * s.ea * g.ell * eps * eps
}

/// Consistent differential-gravity load `mu ell int N^T dg(x(xi)) dxi` (2-point Gauss).
pub fn gravity<T: Field>(
    s: &Section,
    g: &Geometry<T>,
    orbit: &Orbit,
    o_r: &Vector3<f64>,
) -> Dofs<T> {
    let mut out = Dofs::zeros();
    if !orbit.gravity {
        return out;
    }
    let h = 3f64.sqrt() / 6.0;
    for xi in [0.5 - h, 0.5 + h] {
        let x = g.xa * T::c(1.0 - xi) + g.xb * T::c(xi);
        let f = orbit.differential(o_r, &x) * (g.ell * T::c(0.5 * s.mu));
        put(&mut out, 0, g.pt(&(f * T::c(1.0 - xi))));
        put(&mut out, 1, g.pt(&(f * T::c(xi))));
    }
    out
}

/// Differential-gravity potential energy of the element, by the same 2-point Gauss rule as
/// [`gravity`] (whose load is minus its gradient in the node positions).
pub fn gravity_potential(s: &Section, g: &Geometry<f64>, orbit: &Orbit, o_r: &Vector3<f64>) -> f64 {
    if !orbit.gravity {
        return 0.0;
    }
    let h = 3f64.sqrt() / 6.0;
    [0.5 - h, 0.5 + h]
        .iter()
        .map(|xi| orbit.potential(o_r, &(g.xa * (1.0 - xi) + g.xb * *xi)))
        .sum::<f64>()
        * (0.5 * s.mu * g.ell)
}

/// The element's share of its velocity rows of `A K - f`: `M_e a + F_p - F_e - F_d - F_g`.
pub fn rows<T: Field>(
    s: &Section,
    q: &Dofs<T>,
    v: &Dofs<T>,
    a: &Dofs<T>,
    orbit: &Orbit,
    o_r: &Vector3<f64>,
) -> Dofs<T> {
    let g = Geometry::new(q);
    inertia(s, &g, a) + transport(s, &g, v) - internal(s, &g, v) - gravity(s, &g, orbit, o_r)
}

/// One element's inputs as [`rows`] reads them: positions and material coordinates,
/// their rates, and their accelerations.
pub type Input = [[f64; 8]; 3];

/// [`rows`] of four elements of one section at once, in [`F64x4`] lanes: each lane's result
/// is bit for bit `rows::<f64>` of its element.
pub fn rows4(s: &Section, inputs: &[Input; 4], orbit: &Orbit, o_r: &Vector3<f64>) -> [[f64; 8]; 4] {
    let lanes = |m: usize| Dofs::from_fn(|k, _| F64x4(std::array::from_fn(|l| inputs[l][m][k])));
    let r = rows::<F64x4>(s, &lanes(0), &lanes(1), &lanes(2), orbit, o_r);
    std::array::from_fn(|l| std::array::from_fn(|k| r[k].0[l]))
}

/// Kinetic energy of the element's material (velocities are linear in `xi`).
pub fn kinetic_energy(s: &Section, q: &Dofs<f64>, v: &Dofs<f64>) -> f64 {
    0.5 * v.dot(&(mass_matrix(s, q) * v))
}

/// Material velocity `u = x_dot - d p_dot` at both nodes.
pub fn node_material_velocities(q: &Dofs<f64>, v: &Dofs<f64>) -> (Vector3<f64>, Vector3<f64>) {
    let g = Geometry::new(q);
    (g.p(&v.as_slice()[0..4]), g.p(&v.as_slice()[4..8]))
}

/// Linear momentum and angular momentum (about `c`) of the element's material.
pub fn momenta(
    s: &Section,
    q: &Dofs<f64>,
    v: &Dofs<f64>,
    c: &Vector3<f64>,
) -> (Vector3<f64>, Vector3<f64>) {
    let g = Geometry::new(q);
    let (ua, ub) = node_material_velocities(q, v);
    let m = s.mu * g.ell;
    let (ra, rb) = (g.xa - c, g.xb - c);
    let lin = (ua + ub) * (0.5 * m);
    let ang =
        (ra.cross(&ua) / 3.0 + ra.cross(&ub) / 6.0 + rb.cross(&ua) / 6.0 + rb.cross(&ub) / 3.0) * m;
    (lin, ang)
}
