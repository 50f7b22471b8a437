//! The NPFEM-ALE element against MODEL.md section 4, checked independently: the material
//! acceleration of points of a moving-`p` element by finite differences of their positions,
//! D'Alembert's principle integrated by quadrature, and the elastic force as `-dU/dX`.

#![allow(clippy::needless_range_loop)]

use esail::tether::element::{self, Dofs, Geometry, Section};
use nalgebra::{SMatrix, Vector3};

const SEC: Section = Section {
    mu: 6.16e-6,
    ea: 299.4,
    damping: 0.0,
};

/// Smooth node trajectories `(x_a, p_a, x_b, p_b)(t)` with both material coordinates moving.
fn q_at(t: f64) -> Dofs<f64> {
    Dofs::from_column_slice(&[
        2.0 + 0.3 * t.sin(),
        0.1 * t * t,
        -0.2 * (2.0 * t).cos(),
        -0.2 * t + 0.05 * (3.0 * t).sin(),
        12.0 + 0.5 * t,
        3.0 * (0.7 * t).sin(),
        0.4 * t.cos(),
        10.0 + 0.03 * (2.0 * t).cos() + 0.01 * t * t,
    ])
}

fn deriv(f: impl Fn(f64) -> Dofs<f64>, t: f64, h: f64) -> Dofs<f64> {
    (f(t + h) - f(t - h)) / (2.0 * h)
}

/// Position of the material point with coordinate `p` at time `t`.
fn material_point(p: f64, t: f64) -> Vector3<f64> {
    let g = Geometry::new(&q_at(t));
    let xi = (p - q_at(t)[3]) / g.ell;
    g.xa * (1.0 - xi) + g.xb * xi
}

fn shape(g: &Geometry<f64>, xi: f64) -> SMatrix<f64, 3, 8> {
    let mut n = SMatrix::<f64, 3, 8>::zeros();
    for i in 0..3 {
        n[(i, i)] = 1.0 - xi;
        n[(i, 3)] = -(1.0 - xi) * g.d[i];
        n[(i, 4 + i)] = xi;
        n[(i, 7)] = -xi * g.d[i];
    }
    n
}

#[test]
fn material_acceleration_is_shape_times_nodal_plus_transport_term() {
    let t = 0.8;
    let h = 1e-4;
    let q = q_at(t);
    let v = deriv(q_at, t, h);
    let a = deriv(|s| deriv(q_at, s, h), t, h);
    let g = Geometry::new(&q);
    for xi in [0.0, 0.2, 0.55, 1.0] {
        let p = q[3] + xi * g.ell;
        let fd = (material_point(p, t + h) - material_point(p, t) * 2.0 + material_point(p, t - h))
            / (h * h);
        // MODEL.md: a = N_e Xdd_e + a_p, a_p = -2 d_dot ((1 - xi) dp_a + xi dp_b).
        let ap = element::d_dot(&g, &v) * (-2.0 * ((1.0 - xi) * v[3] + xi * v[7]));
        let closed = shape(&g, xi) * a + ap;
        assert!(
            (fd - closed).norm() < 1e-6 * closed.norm().max(1e-3),
            "xi {xi}: {fd} vs {closed}"
        );
    }
}

#[test]
fn mass_matrix_and_transport_force_follow_from_dalembert() {
    // M_e Xdd + F_p = mu ell int_0^1 N^T a(xi) dxi, a(xi) from finite differences of the
    // material points' positions; 3-point Gauss is exact for this quadratic integrand.
    let t = 1.3;
    let h = 1e-4;
    let q = q_at(t);
    let v = deriv(q_at, t, h);
    let a = deriv(|s| deriv(q_at, s, h), t, h);
    let g = Geometry::new(&q);
    let mut integral = Dofs::zeros();
    let r = (0.6f64).sqrt();
    for (xi, w) in [
        (0.5 - 0.5 * r, 5.0 / 18.0),
        (0.5, 8.0 / 18.0),
        (0.5 + 0.5 * r, 5.0 / 18.0),
    ] {
        let p = q[3] + xi * g.ell;
        let acc = (material_point(p, t + h) - material_point(p, t) * 2.0
            + material_point(p, t - h))
            / (h * h);
        integral += shape(&g, xi).transpose() * acc * (w * SEC.mu * g.ell);
    }
    let model = element::inertia(&SEC, &g, &a) + element::transport(&SEC, &g, &v);
    assert!(
        (model - integral).norm() < 1e-6 * integral.norm(),
        "{model} vs {integral}"
    );
    // And the inertia term is the closed-form matrix times the accelerations.
    let m = element::mass_matrix(&SEC, &q);
    assert!((m * a - element::inertia(&SEC, &g, &a)).norm() < 1e-14 * (m * a).norm());
}

#[test]
fn mass_matrix_closed_form_and_null_vectors() {
    let q = q_at(0.4);
    let g = Geometry::new(&q);
    let m = element::mass_matrix(&SEC, &q);
    let mut p = SMatrix::<f64, 3, 4>::zeros();
    for i in 0..3 {
        p[(i, i)] = 1.0;
        p[(i, 3)] = -g.d[i];
    }
    let ptp = p.transpose() * p;
    let w = [[1.0 / 3.0, 1.0 / 6.0], [1.0 / 6.0, 1.0 / 3.0]];
    for a in 0..2 {
        for b in 0..2 {
            let block = m.fixed_view::<4, 4>(4 * a, 4 * b);
            assert!((block - ptp * (SEC.mu * g.ell * w[a][b])).norm() < 1e-18);
        }
    }
    // Moving a node along d while shifting its p by the same amount moves no material.
    for node in 0..2 {
        let mut nv = Dofs::zeros();
        for i in 0..3 {
            nv[4 * node + i] = g.d[i];
        }
        nv[4 * node + 3] = 1.0;
        assert!((m * nv).norm() < 1e-18);
    }
}

#[test]
fn kinetic_energy_is_that_of_the_material() {
    let t = 0.9;
    let h = 1e-5;
    let q = q_at(t);
    let v = deriv(q_at, t, h);
    let g = Geometry::new(&q);
    let r = (0.6f64).sqrt();
    let mut ke = 0.0;
    for (xi, w) in [
        (0.5 - 0.5 * r, 5.0 / 18.0),
        (0.5, 8.0 / 18.0),
        (0.5 + 0.5 * r, 5.0 / 18.0),
    ] {
        let p = q[3] + xi * g.ell;
        let vel = (material_point(p, t + h) - material_point(p, t - h)) / (2.0 * h);
        ke += 0.5 * SEC.mu * g.ell * w * vel.norm_squared();
    }
    let model = element::kinetic_energy(&SEC, &q, &v);
    assert!((model - ke).abs() < 1e-8 * ke);
}

#[test]
fn elastic_force_is_minus_the_strain_energy_gradient() {
    let mut q = q_at(0.2);
    // Stretch it: x_b further out than its unstretched length.
    q[4] = q[0] + 10.3;
    let f = element::elastic(&SEC, &Geometry::new(&q));
    for i in 0..8 {
        let h = 1e-6;
        let (mut qp, mut qm) = (q, q);
        qp[i] += h;
        qm[i] -= h;
        let du = (element::strain_energy(&SEC, &Geometry::new(&qp))
            - element::strain_energy(&SEC, &Geometry::new(&qm)))
            / (2.0 * h);
        assert!(
            (f[i] + du).abs() < 1e-6 * f.norm(),
            "dof {i}: {} vs {}",
            f[i],
            -du
        );
    }
    // Tension pulls node a towards b, and the drum-side p row carries -T (1 + eps / 2).
    let g = Geometry::new(&q);
    let t = element::tension(&SEC, &g, &Dofs::zeros());
    assert!(t > 0.0 && f[0] * (q[4] - q[0]) > 0.0);
    assert!((f[3] + t * (1.0 + 0.5 * g.strain())).abs() < 1e-15);
}

#[test]
fn slack_element_carries_no_force() {
    let mut q = q_at(0.2);
    q[4] = q[0] + 9.0;
    q[5] = q[1];
    q[6] = q[2];
    let g = Geometry::new(&q);
    assert!(g.strain() < 0.0);
    assert_eq!(element::tension(&SEC, &g, &Dofs::zeros()), 0.0);
    assert_eq!(element::elastic(&SEC, &g).norm(), 0.0);
}

#[test]
fn split_node_has_the_material_velocity_and_acceleration() {
    use esail::tether::split::{NodeKinematics, material_acceleration, material_node};
    let t = 0.7;
    let h = 1e-4;
    let q = q_at(t);
    let v = deriv(q_at, t, h);
    let a = deriv(|s| deriv(q_at, s, h), t, h);
    let node = |o: usize| NodeKinematics {
        x: Vector3::new(q[o], q[o + 1], q[o + 2]),
        p: q[o + 3],
        v: Vector3::new(v[o], v[o + 1], v[o + 2]),
        pd: v[o + 3],
    };
    let (na, nb) = (node(0), node(4));
    let p = q[3] + 0.3 * (q[7] - q[3]);
    let new = material_node(&na, &nb, p);
    let fd_v = (material_point(p, t + h) - material_point(p, t - h)) / (2.0 * h);
    let fd_a = (material_point(p, t + h) - material_point(p, t) * 2.0 + material_point(p, t - h))
        / (h * h);
    assert!((new.x - material_point(p, t)).norm() < 1e-12);
    assert!((new.v - fd_v).norm() < 1e-7 * fd_v.norm());
    let acc = material_acceleration(
        &na,
        &nb,
        (Vector3::new(a[0], a[1], a[2]), a[3]),
        (Vector3::new(a[4], a[5], a[6]), a[7]),
        p,
    );
    assert!((acc - fd_a).norm() < 1e-6 * fd_a.norm());
}

/// A damped section: `c = 0.5 N s`.
const DAMPED: Section = Section {
    damping: 0.5,
    ..SEC
};

#[test]
fn strain_rate_is_the_time_derivative_of_the_strain() {
    // Both material coordinates move: the rate at fixed material points still equals
    // d/dt of eps(q(t)), since the strain is uniform in the element.
    let (t, h) = (0.4, 1e-5);
    let eps = |s: f64| Geometry::new(&q_at(s)).strain();
    let fd = (eps(t + h) - eps(t - h)) / (2.0 * h);
    let g = Geometry::new(&q_at(t));
    let rate = element::strain_rate(&g, &deriv(q_at, t, 1e-4));
    assert!((rate - fd).abs() < 1e-6 * fd.abs(), "{rate} vs {fd}");
}

#[test]
fn damping_force_dissipates_ell_td_times_the_strain_rate() {
    // F_d = -ell T_d d eps / d q, so its power on the nodal rates is -ell T_d deps/dt <= 0.
    let (t, h) = (0.4, 1e-4);
    let q = q_at(t);
    let g = Geometry::new(&q);
    assert!(g.strain() > 0.0);
    for sign in [1.0, -1.0] {
        let v = deriv(q_at, t, h) * sign;
        let rate = element::strain_rate(&g, &v);
        let td = element::viscous_tension(&DAMPED, &g, &v);
        let viscous = element::internal(&DAMPED, &g, &v) - element::elastic(&DAMPED, &g);
        let power = viscous.dot(&v);
        assert!((power + g.ell * td * rate).abs() < 1e-9 * (g.ell * td * rate).abs());
        assert!(power <= 0.0, "damping must not do positive work: {power}");
        // Unclamped here: T_d = c deps/dt, and the total tension is EA eps + T_d.
        assert!((td - 0.5 * rate).abs() < 1e-15);
        let total = element::tension(&DAMPED, &g, &v);
        assert!((total - (SEC.ea * g.strain() + td)).abs() < 1e-13);
    }
}

#[test]
fn damping_never_pushes() {
    // A taut element shortening fast: the damping relaxes the tension to zero, not below.
    let q = q_at(0.4);
    let g = Geometry::new(&q);
    let v = deriv(q_at, 0.4, 1e-4) * -1e6;
    assert!(SEC.ea * g.strain() + 0.5 * element::strain_rate(&g, &v) < 0.0);
    assert_eq!(element::tension(&DAMPED, &g, &v), 0.0);
    let f = element::internal(&DAMPED, &g, &v);
    assert!(f.fixed_rows::<3>(0).norm() == 0.0 && f.fixed_rows::<3>(4).norm() == 0.0);
    // A slack element: no force whatever its rate.
    let mut qs = q;
    qs[4] = qs[0] + 9.0;
    qs[5] = qs[1];
    qs[6] = qs[2];
    let gs = Geometry::new(&qs);
    assert!(gs.strain() < 0.0);
    let vs = deriv(q_at, 0.4, 1e-4) * 1e6;
    assert_eq!(element::internal(&DAMPED, &gs, &vs).norm(), 0.0);
    assert_eq!(element::tension(&DAMPED, &gs, &vs), 0.0);
}

/// An element going taut while extending: its tension rises continuously from zero (no jump
/// to `c deps/dt`, for which the implicit stage equations need not have a solution), is the
/// Kelvin-Voigt tension from [`element::DAMPING_ONSET_STRAIN`] on, and inside the onset band
/// its derivative (dual numbers, as in the Jacobian) is the difference quotient's.
#[test]
fn the_damped_tension_rises_continuously_where_an_element_goes_taut() {
    use esail::scalar::{Dual, seed, split};
    let onset = element::DAMPING_ONSET_STRAIN;
    // Element along x, unstretched length 10, extending at 1 m/s: deps/dt = 0.1 /s.
    let at = |eps: f64| {
        let mut q = Dofs::zeros();
        q[3] = 0.0;
        q[4] = 10.0 * (1.0 + eps);
        q[7] = 10.0;
        let mut v = Dofs::zeros();
        v[4] = 1.0;
        (q, v)
    };
    let tension = |eps: f64| {
        let (q, v) = at(eps);
        element::tension(&DAMPED, &Geometry::new(&q), &v)
    };
    let rate = {
        let (q, v) = at(0.0);
        element::strain_rate(&Geometry::new(&q), &v)
    };
    assert!((rate - 0.1).abs() < 1e-15);
    assert_eq!(tension(-1e-9), 0.0);
    assert_eq!(tension(0.0), 0.0);
    // Just taut: a tension of the order of the strain, not c deps/dt = 0.05 N.
    for eps in [1e-14, 1e-12, 1e-9] {
        let t = tension(eps);
        // The strain as computed (10 (1 + eps) is rounded to a double).
        let actual = Geometry::new(&at(eps).0).strain();
        let bound = (SEC.ea + 0.5 * rate / onset) * actual * (1.0 + 1e-9);
        assert!(t > 0.0 && t <= bound, "eps {eps}: {t} > {bound}");
    }
    // Past the onset: Kelvin-Voigt.
    for eps in [onset, 2.0 * onset, 1e-4] {
        let (q, v) = at(eps);
        let g = Geometry::new(&q);
        let kv = SEC.ea * g.strain() + 0.5 * element::strain_rate(&g, &v);
        assert!((tension(eps) - kv).abs() <= 1e-14 * kv, "eps {eps}");
    }
    // Inside the band, d T / d q by dual numbers against a central difference in x_b.
    let eps = 0.4 * onset;
    let (q, v) = at(eps);
    let x = seed(&q);
    let qd = Dofs::from_fn(|i, _| x[i]);
    let vd = v.map(Dual::<8>::from);
    let td = element::tension(&DAMPED, &Geometry::new(&qd), &vd);
    let (_, jac) = split(&nalgebra::SVector::<Dual<8>, 1>::new(td));
    let exact = jac[(0, 4)];
    let h = 1e-3 * onset * 10.0;
    let mut qp = q;
    let mut qm = q;
    qp[4] += h;
    qm[4] -= h;
    let fd = |q: &Dofs<f64>| element::tension(&DAMPED, &Geometry::new(q), &v);
    let diff = (fd(&qp) - fd(&qm)) / (2.0 * h);
    assert!(
        (exact - diff).abs() <= 1e-6 * diff.abs(),
        "{exact} vs {diff}"
    );
}

/// A negative `tether.axial_damping` is MoorDyn's `BA/-zeta`: `BA = zeta (L/N) sqrt(EA w)`
/// (MoorDyn's documentation, "Model Stability and Segment Damping"). For the nylon line of
/// MoorDyn's sample input (EA = 2,515,288 N, w = 13.76 kg/m) at zeta = 0.8, 100 m in 20
/// segments: `BA = 0.8 * 5 * sqrt(2515288 * 13.76) = 4 * 5883.0573 = 23532.229 N s`.
#[test]
fn a_negative_damping_is_moordyns_ba_of_that_damping_ratio() {
    let nylon = Section {
        mu: 13.76,
        ea: 2_515_288.0,
        damping: -0.8,
    };
    let c: f64 = nylon.damping_coefficient(100.0 / 20.0);
    assert!((c - 23_532.229_092_884_5).abs() < 1e-9 * c, "{c}");
    // The ratio of an element twice as long is the same, its coefficient twice as large.
    let c2: f64 = nylon.damping_coefficient(10.0);
    assert!((c2 - 2.0 * 23_532.229_092_884_5).abs() < 1e-9 * c2, "{c2}");
    assert_eq!(nylon.damping_ratio(5.0), 0.8);
    let given = Section {
        damping: 23_532.229_092_884_5,
        ..nylon
    };
    assert!((given.damping_ratio(5.0) - 0.8).abs() < 1e-12);
}

mod four_at_once {
    //! `element::rows4` (four elements in `F64x4` lanes) is the scalar `element::rows`, bit
    //! for bit, on either side of the tension law's kink, with and without damping and gravity.
    use super::*;
    use esail::force::gravity::{AU_M, Orbit};
    use esail::tether::element::Input;
    use proptest::prelude::*;

    fn same_bits(s: &Section, orbit: &Orbit, t: f64, inputs: &[Input; 4]) {
        let o_r = orbit.reference(t);
        let four = element::rows4(s, inputs, orbit, &o_r);
        for (l, x) in inputs.iter().enumerate() {
            let d = |m: usize| Dofs::from(x[m]);
            let one = element::rows::<f64>(s, &d(0), &d(1), &d(2), orbit, &o_r);
            for k in 0..8 {
                assert_eq!(
                    four[l][k].to_bits(),
                    one[k].to_bits(),
                    "lane {l} row {k}: {} against {}",
                    four[l][k],
                    one[k]
                );
            }
        }
    }

    fn element() -> impl Strategy<Value = Input> {
        // Node b 1-3 m from node a along a random direction, its material coordinate 2 m on:
        // strains from -50 % to +50 %, some exactly at the kink (stretch 1).
        (
            prop::array::uniform3(-50.0..50.0f64),
            prop::array::uniform3(-1.0..1.0f64),
            prop_oneof![Just(2.0), 1.0..3.0f64],
            prop::array::uniform8(-2.0..2.0f64),
            prop::array::uniform8(-50.0..50.0f64),
        )
            .prop_filter("a direction", |(_, u, ..)| {
                u.iter().map(|c| c * c).sum::<f64>() > 1e-3
            })
            .prop_map(|(xa, u, len, v, a)| {
                let n = u.iter().map(|c| c * c).sum::<f64>().sqrt();
                let pa = xa[0] * 0.1;
                let mut q = [xa[0], xa[1], xa[2], pa, 0.0, 0.0, 0.0, pa + 2.0];
                for i in 0..3 {
                    q[4 + i] = xa[i] + u[i] / n * len;
                }
                [q, v, a]
            })
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]
        #[test]
        fn four_lanes_are_four_scalar_evaluations(
            inputs in prop::array::uniform4(element()),
            damping in prop_oneof![Just(0.0), Just(0.05), Just(-0.8)],
            gravity in any::<bool>(),
            t in 0.0..1e5f64,
        ) {
            let s = Section { damping, ..SEC };
            let orbit = Orbit::circular(AU_M, 1.3271244e20, gravity);
            same_bits(&s, &orbit, t, &inputs);
        }
    }

    #[test]
    fn special_elements_too() {
        // A slack element at rest, one exactly at its unstretched length, a taut one shortening
        // so fast that the damping clamps its tension to zero, and one with zero velocities
        // (signed zeros in the rows).
        let orbit = Orbit::circular(AU_M, 1.3271244e20, true);
        let at = |len: f64, rate: f64| -> Input {
            let q = [1.0, 2.0, 3.0, 0.5, 1.0 + len, 2.0, 3.0, 2.5];
            let mut v = [0.0; 8];
            v[4] = rate;
            [q, v, [0.0; 8]]
        };
        let damped = Section {
            damping: -0.8,
            ..SEC
        };
        for s in [SEC, damped] {
            same_bits(
                &s,
                &orbit,
                10.0,
                &[at(1.5, 0.0), at(2.0, 0.0), at(2.1, -1e4), at(2.2, 0.0)],
            );
        }
    }
}
