//! Case A (constant-length tethers, MODEL.md section 11) over a shortened window: the
//! controller holds the hub spin, the pre-stretched tethers rotate rigidly with the hub at a
//! steady tension, libration stays negligible, and Newton needs one or two iterations a step
//! (more would mean a Jacobian error; the paper's ceiling is 18).

mod common;

use common::case;
use esail::sim::Simulation;

#[test]
fn case_a_is_a_steady_spin() {
    let mut c = case("A");
    c.integrator.t_end_s = 10.0;
    let mut sim = Simulation::new(&c);
    let spin = 0.48;
    let t0 = sim.observe().tethers[0].tension_hub;
    let (mut t_min, mut t_max) = (t0, t0);
    let (mut iters_max, mut res_max) = (0, 0.0f64);
    let mut worst = [0.0f64; 4];
    while !sim.done() {
        iters_max = iters_max.max(sim.step().expect("step converges"));
        res_max = res_max.max(sim.integrator.last_residual);
        if !sim.steps.is_multiple_of(50) {
            continue;
        }
        let o = sim.observe();
        let hub = o.omega.z.to_degrees();
        worst[0] = worst[0].max((hub - spin).abs());
        for t in &o.tethers {
            worst[1] = worst[1].max((t.ru_spin.to_degrees() - hub).abs());
            worst[2] = worst[2].max(t.alpha.to_degrees().abs());
            worst[3] = worst[3].max(t.beta.to_degrees().abs());
            t_min = t_min.min(t.tension_hub);
            t_max = t_max.max(t.tension_hub);
        }
    }
    assert!(worst[0] <= 1e-6, "hub spin off by {:e} deg/s", worst[0]);
    assert!(
        worst[1] <= 1e-4,
        "remote units off the hub spin by {:e} deg/s",
        worst[1]
    );
    assert!(
        worst[2] < 0.01 && worst[3] < 0.01,
        "libration {:?} deg",
        &worst[2..]
    );
    assert!(
        (t_max - t_min) / t0 <= 0.01,
        "tension range {t_min:e}..{t_max:e} N"
    );
    assert!(iters_max <= 3, "Newton needed {iters_max} iterations");
    assert!(res_max <= 1e-10, "residual {res_max:e}");
}
