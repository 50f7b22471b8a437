//! Heliocentric magnitudes never enter a strain: a tether integrated in the Encke frame at
//! 1 AU gives the same tension history as the same tether with no reference orbit at all
//! (gravity off), to far better than the round-off a heliocentric difference would leave.

mod common;

use common::case;
use esail::force::gravity::AU_M;
use esail::sim::Simulation;

fn tension_history(gravity: bool) -> Vec<f64> {
    let mut c = case("A");
    c.orbit.gravity = gravity;
    c.tether.initial_elements = 2;
    c.tether.initial_alpha_deg = Some(vec![3.0, 0.0, 0.0, 0.0]);
    let mut sim = Simulation::new(&c);
    let mut out = Vec::new();
    for _ in 0..2000 {
        sim.step().unwrap();
        out.push(sim.observe().tethers[0].tension_hub);
    }
    out
}

#[test]
fn strain_does_not_depend_on_the_heliocentric_distance() {
    let at_1au = tension_history(true);
    let at_origin = tension_history(false);
    let worst = at_1au
        .iter()
        .zip(&at_origin)
        .map(|(a, b)| (a - b).abs() / b)
        .fold(0.0, f64::max);
    // Tidal acceleration ~ 3 mu / R^3 * 12 m ~ 5e-13 m/s^2 against ~1e-3 m/s^2 of
    // centripetal acceleration: the physical difference is below 1e-9 relative.
    assert!(worst < 1e-8, "tension differs by {worst:e} relative");

    // What a heliocentric difference would do: positions at 1 AU carry ~3e-5 m of round-off,
    // the same size as this tether's elastic stretch (~4e-5 m).
    let (model, z) = esail::setup::build(&case("A"));
    let b = model.node(0, 0);
    // Tether 1 starts along Z_g: put the Sun on that line, where round-off bites.
    let o = nalgebra::Vector3::new(0.0, 0.0, AU_M);
    let xa = o + nalgebra::Vector3::new(z[b], z[b + 1], z[b + 2]);
    let xb = o + nalgebra::Vector3::new(z[b + 8], z[b + 9], z[b + 10]);
    let ell = z[b + 11] - z[b + 3];
    let naive = (xb - xa).norm() / ell - 1.0;
    let encke =
        (nalgebra::Vector3::new(z[b + 8] - z[b], z[b + 9] - z[b + 1], z[b + 10] - z[b + 2])).norm()
            / ell
            - 1.0;
    assert!(
        (naive - encke).abs() > 1e-3 * encke,
        "expected round-off in the naive strain"
    );
}
