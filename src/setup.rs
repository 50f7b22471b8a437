//! From a case file to the assembled model and its initial state (MODEL.md section 11):
//! straight tethers rotating rigidly with the hub, pre-stretched to the discrete relative
//! equilibrium of the spinning sail, material streaming out at the deployment speed.

use crate::case::Case;
use crate::control::Controller;
use crate::force::gravity::{AU_M, Orbit};
use crate::frame::r0;
use crate::hub::{self, Cylinder};
use crate::system::Model;
use crate::tether::element::Section;
use crate::tether::thrust::{self, Law};
use crate::tether::{Tether, equilibrium, split};
use nalgebra::Vector3;

/// The model and its initial state `Z(0)`.
pub fn build(case: &Case) -> (Model, Vec<f64>) {
    let orbit = Orbit::elliptic(
        case.orbit.radius_au * AU_M,
        case.orbit.eccentricity.unwrap_or(0.0),
        case.orbit.true_anomaly_deg.unwrap_or(0.0).to_radians(),
        case.orbit.mu_sun_m3ps2,
        case.orbit.gravity,
    );
    let hubc = Cylinder {
        mass: case.hub.mass_kg,
        radius: case.hub.radius_m,
        height: case.hub.height_m,
    };
    let rate = Vector3::from(case.spin.rate_degps).map(f64::to_radians);
    let control = Controller {
        omega_d: rate,
        kp: case.spin.kp,
        kd: case.spin.kd,
        enabled: case.spin.control && !(case.spin.kp == 0.0 && case.spin.kd == 0.0),
        sail_angle: case.spin.sail_angle_deg.unwrap_or(0.0).to_radians(),
        hold_rate: if case.spin.hold.as_deref() == Some("sunline") {
            orbit.rate()
        } else {
            0.0
        },
    };
    let tc = &case.tether;
    // Each tether's own values: the shared ones with its override applied.
    let values: Vec<_> = (0..tc.count).map(|j| case.tether_values(j)).collect();
    let n_el = tc.initial_elements.max(1);
    let ell = |l: f64| vec![l / n_el as f64; n_el];
    let p_ref = |l: f64| -> Vec<f64> { (0..=n_el).map(|i| i as f64 * l / n_el as f64).collect() };
    let dep = &case.deployment;
    let thrust_law = Law {
        kind: case
            .thrust
            .law
            .as_deref()
            .and_then(thrust::Kind::parse)
            .unwrap_or(thrust::Kind::Constant),
        force: case.thrust.force_n,
        k_alpha: case.thrust.k_alpha_n_per_rad.unwrap_or(0.0),
        k_rate: case.thrust.k_rate_ns_per_rad.unwrap_or(0.0),
        max_force: case.thrust.max_force_n.unwrap_or(f64::INFINITY),
        spin: rate.z,
        on: true,
    };
    let split_velocity = dep
        .split_velocity
        .as_deref()
        .and_then(split::Velocity::parse)
        .unwrap_or(split::Velocity::Material);
    let min_ratio = dep
        .min_element_ratio
        .unwrap_or(crate::case::Deployment::MIN_ELEMENT_RATIO);
    // The paper staggers its four tethers' split lengths by 1 % each, 3 % from the first to
    // the last, so that their splits do not coincide. Up to four tethers spread the same 3 %
    // evenly (four: 1 %, the paper's exactly); a larger sail takes four such lengths in turn,
    // tether `j` the `(j mod 4)`-th. Read literally, 1 % a tether would give the 100th of a
    // sail 1.99 L_s; and every distinct length is a mesh change of its own, after each of
    // which the whole sail's Newton matrix is analysed and factorised anew: four lengths
    // instead of 100 run `sail-100x20km`'s first 3,000 s 1.18x faster on two threads (2,031
    // factorisations against 2,653; BENCHMARKS.md). Every fourth tether of an evenly spread
    // sail splits at the same instant, and their pulls cancel on the hub as the paper's four
    // do.
    let lengths = tc.count.clamp(1, 4);
    let stagger = if lengths > 1 {
        3.0 / (lengths - 1) as f64
    } else {
        1.0
    };
    let mut tethers = Vec::with_capacity(tc.count);
    for (j, v) in values.iter().enumerate() {
        let anchor = Vector3::from(tc.anchors_m[j]);
        let radial = Vector3::new(anchor.x, anchor.y, 0.0).normalize();
        let ls = (1.0 + 0.01 * (j % lengths) as f64 * stagger) * case.deployment.element_length_m;
        let reel = case.reel(j);
        let section = Section::round_wire(
            v.diameter_m,
            v.density_kgpm3,
            v.youngs_modulus_pa,
            tc.axial_damping,
        );
        tethers.push(Tether {
            anchor,
            radial,
            section,
            tip_mass: v.remote_unit_mass_kg,
            thrust: case.thrust.force_n,
            thrust_law,
            split_velocity,
            split_length: ls,
            max_length: case.deployment.max_element_ratio * ls,
            min_length: min_ratio * ls,
            split: case.deployment.split,
            max_elements: case.deployment.max_elements,
            drum: reel.drum(),
            reel,
            p_ref: p_ref(v.initial_length_m),
        });
    }
    let mut model = Model::new(orbit, hubc, control, tethers);
    // Validation has read the tables (and refused bad ones).
    model.wind = case.esail.as_ref().and_then(|e| {
        e.solar_wind(case.tether.count)
            .unwrap_or_else(|e| panic!("an unvalidated case: {e}"))
    });

    let mut z = vec![0.0; model.layout.n_z];
    let rate0 = control.initial_rate();
    z[hub::RATE..hub::RATE + 3].copy_from_slice(rate0.as_slice());
    // The sail angle: a roll about body x, the orbit normal (`T_b2g = R0 Rx(delta)`), which
    // turns the spin axis from the Sun line towards the orbital motion for delta > 0.
    let delta = control.sail_angle;
    z[hub::ATT] = delta;
    let t0 = r0() * nalgebra::Rotation3::from_axis_angle(&Vector3::x_axis(), delta).into_inner();
    for (j, tether) in model.tethers.iter().enumerate() {
        let deg = |v: &Option<Vec<f64>>| v.as_ref().map_or(0.0, |a| a[j].to_radians());
        let (alpha, beta) = (deg(&tc.initial_alpha_deg), deg(&tc.initial_beta_deg));
        let dir = tether.radial * (beta.cos() * alpha.cos())
            + tether.spin_direction() * (beta.cos() * alpha.sin())
            + Vector3::z() * beta.sin();
        let r_a = tether.anchor.xy().norm();
        let length = values[j].initial_length_m;
        let s = if tc.prestretch {
            equilibrium::relative_equilibrium(
                &ell(length),
                &tether.section,
                tether.tip_mass,
                r_a,
                rate.z,
            )
        } else {
            p_ref(length)
        };
        let speed = tether.drum.speed_at(0.0);
        for (i, &si) in s.iter().enumerate() {
            let body = tether.anchor + dir * si;
            let stream = if i == 0 {
                Vector3::zeros()
            } else {
                dir * speed
            };
            let x = t0 * body;
            let v = t0 * (rate0.cross(&body) + stream);
            let b = model.node(j, i);
            z[b..b + 3].copy_from_slice(x.as_slice());
            z[b + 3] = tether.p_ref[i];
            z[b + 4..b + 7].copy_from_slice(v.as_slice());
            z[b + 7] = if i == 0 { -speed } else { 0.0 };
        }
    }
    (model, z)
}
