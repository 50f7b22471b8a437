//! Case input: the built-in cases A-J, reading and writing case TOML, `--set` overrides and
//! validation. Every rejected input must say which field (dotted path) or file is at fault,
//! and no input, however mangled, may panic the reader or the validator.

use esail::case::*;
use proptest::prelude::*;

/// Case A as the issue specifies it (spin.control, tether.initial_elements and
/// tether.prestretch left to their defaults).
const CASE_A: &str = r#"
name = "A"
description = "constant-length tethers, validation"
[hub]
mass_kg = 400.0
radius_m = 2.0
height_m = 2.0
[orbit]
radius_au = 1.0
mu_sun_m3ps2 = 1.3271244e20
gravity = true
[spin]
rate_degps = [1.141e-5, 0.0, 0.48]
kp = 1.0e6
kd = 1.0e6
[tether]
count = 4
anchors_m = [[2.0, 0.0, 0.0], [0.0, 2.0, 0.0], [-2.0, 0.0, 0.0], [0.0, -2.0, 0.0]]
density_kgpm3 = 1440.0
diameter_m = 7.38e-5
youngs_modulus_pa = 7.0e10
initial_length_m = 10.0
remote_unit_mass_kg = 1.5
initial_alpha_deg = [0.0, 0.0, 0.0, 0.0]
initial_beta_deg = [0.0, 0.0, 0.0, 0.0]
[deployment]
speed_mps = 0.0
split = false
element_length_m = 20.0
max_element_ratio = 1.65
[thrust]
force_n = 0.0
[integrator]
dt_s = 5.0e-4
t_end_s = 750.0
tolerance = 1.0e-10
max_iterations = 100
[output]
interval_s = 0.5
"#;

fn case(name: &str) -> Case {
    builtin(name).unwrap()
}

fn sets(items: &[&str]) -> Vec<String> {
    items.iter().map(|s| s.to_string()).collect()
}

/// `case` with `items` set; panics if the overrides themselves are refused.
fn with(name: &str, items: &[&str]) -> Case {
    apply_sets(case(name), &sets(items)).unwrap()
}

/// Asserts that `case` fails validation with `Invalid` on `field`, and that the message names it.
fn assert_invalid(case: &Case, field: &str) {
    match validate(case) {
        Err(e @ CaseError::Invalid { .. }) => {
            assert!(
                matches!(&e, CaseError::Invalid { field: f, .. } if f == field),
                "wrong field in: {e}"
            );
            assert!(e.to_string().contains(field), "{e} does not name {field}");
        }
        other => panic!("expected Invalid on {field}, got {other:?}"),
    }
}

// ---------------------------------------------------------------------------------------------
// Built-in cases

#[test]
fn builtin_names_are_the_papers_a_to_j_then_the_deployments_and_the_e_sail() {
    let paper = ["A", "B", "C", "D", "E", "F", "G", "H", "I", "J"];
    assert_eq!(esail::case::paper_names(), paper);
    assert_eq!(builtin_names()[..10], paper);
    assert_eq!(
        builtin_names()[10..],
        [
            "deploy-2km",
            "deploy-20km",
            "sail-100x20km",
            "esail-160m",
            "esail-tilted",
            "esail-deploy-2km",
            "esail-sail-100x20km",
            "retrieve-160m",
            "retrieve-160m-constant"
        ]
    );
}

#[test]
fn the_deployment_cases_are_case_e_under_control_to_2_and_20_km() {
    for (name, target, max_elements) in [("deploy-2km", 2000.0, 8), ("deploy-20km", 20_000.0, 16)] {
        let c = case(name);
        assert_eq!(c.name, name);
        assert_eq!(case(&name.to_uppercase()), c);
        assert_eq!(c.deployment.target_length_m, Some(target));
        assert_eq!(c.deployment.max_elements, Some(max_elements));
        assert_eq!(c.thrust.law.as_deref(), Some("libration"));
        assert_eq!(c.integrator.step, "adaptive");
        // The drums stop (after both ramps) before the run ends.
        let ramp = c.deployment.ramp_s.unwrap();
        let stop = ramp + (target - c.tether.initial_length_m) / c.deployment.speed_mps;
        assert!(stop < c.integrator.t_end_s, "{name}: stops at {stop} s");
        // Every key the case gives is used by its law.
        assert!(esail::case::warnings(&c).is_empty(), "{name}");
        // Everything else is case E.
        let mut same = c.clone();
        let e = case("E");
        same.name = e.name.clone();
        same.description = e.description.clone();
        same.thrust = e.thrust.clone();
        same.deployment = e.deployment.clone();
        same.tether.axial_damping = e.tether.axial_damping;
        same.integrator.step = e.integrator.step.clone();
        same.integrator.dt_max_s = e.integrator.dt_max_s;
        same.integrator.t_end_s = e.integrator.t_end_s;
        same.output.interval_s = e.output.interval_s;
        assert_eq!(same, e, "{name} differs from E beyond its control");
    }
}

#[test]
fn the_whole_e_sail_is_the_whole_sail_with_the_wind_on_where_its_drums_stop() {
    let e = case("esail-sail-100x20km");
    let d = case("sail-100x20km");
    let dep = &d.deployment;
    let drum = esail::tether::Drum::profiled(
        dep.speed_mps,
        dep.ramp_s.unwrap(),
        dep.target_length_m.map(|l| l - d.tether.initial_length_m),
    );
    let wind = e.esail.as_ref().expect("the force is on");
    assert!(wind.enabled);
    assert_eq!(wind.on_s, Some(drum.corners()[2]));
    assert!(e.integrator.t_end_s > drum.corners()[2] + wind.ramp_s.unwrap());
    let mut same = e.clone();
    same.name = d.name.clone();
    same.description = d.description.clone();
    same.esail = None;
    same.integrator.t_end_s = d.integrator.t_end_s;
    assert_eq!(
        same, d,
        "esail-sail-100x20km differs from sail-100x20km beyond its wind"
    );
    assert!(
        esail::case::warnings(&e).is_empty(),
        "{:?}",
        esail::case::warnings(&e)
    );
}

#[test]
fn the_whole_sail_is_deploy_20km_with_100_tethers_evenly_around_the_rim() {
    let c = case("sail-100x20km");
    assert_eq!(c.tether.count, 100);
    assert_eq!(c.tether.anchors_m.len(), 100);
    assert_eq!(c.tether.initial_alpha_deg.as_ref().map(Vec::len), Some(100));
    assert_eq!(c.tether.initial_beta_deg.as_ref().map(Vec::len), Some(100));
    let r = c.hub.radius_m;
    for (j, a) in c.tether.anchors_m.iter().enumerate() {
        // On the rim, in the spin plane, 3.6 deg after the one before (the first on +x).
        assert!(
            (a[0].hypot(a[1]) - r).abs() < 1e-12 && a[2] == 0.0,
            "{j}: {a:?}"
        );
        let phi = a[1].atan2(a[0]).rem_euclid(std::f64::consts::TAU);
        let want = std::f64::consts::TAU * j as f64 / 100.0;
        assert!((phi - want).abs() < 1e-12, "{j}: {phi} against {want}");
    }
    // Its spread sums to no net pull on the hub.
    let sum = c
        .tether
        .anchors_m
        .iter()
        .fold([0.0; 2], |s, a| [s[0] + a[0], s[1] + a[1]]);
    assert!(sum[0].abs() < 1e-12 && sum[1].abs() < 1e-12, "{sum:?}");
    assert!(esail::case::warnings(&c).is_empty());
    // Everything else is deploy-20km's.
    let d = case("deploy-20km");
    let mut same = c.clone();
    same.name = d.name.clone();
    same.description = d.description.clone();
    same.tether.count = d.tether.count;
    same.tether.anchors_m = d.tether.anchors_m.clone();
    same.tether.initial_alpha_deg = d.tether.initial_alpha_deg.clone();
    same.tether.initial_beta_deg = d.tether.initial_beta_deg.clone();
    assert_eq!(
        same, d,
        "sail-100x20km differs from deploy-20km beyond its tethers"
    );
    // The library's rim spread is case A's four anchors for four.
    for (got, want) in esail::case::rim_anchors(4, 2.0)
        .iter()
        .zip(&case("A").tether.anchors_m)
    {
        for k in 0..3 {
            assert!((got[k] - want[k]).abs() < 1e-15, "{got:?} against {want:?}");
        }
    }
}

#[test]
fn case_a_is_the_issue_contract() {
    let parsed = from_toml_str(CASE_A, "CASE_A").unwrap();
    assert_eq!(case("A"), parsed);
    assert!(parsed.spin.control);
    assert_eq!(parsed.tether.initial_elements, 1);
    assert!(parsed.tether.prestretch);
    assert!(parsed.jams.is_empty());
}

#[test]
fn cases_b_to_j_follow_table_3() {
    // name, v_deploy, thrust, split, jam
    let table = [
        ("B", 0.2, 0.0, false, false),
        ("C", 0.2, 0.0, true, false),
        ("D", 0.2, 0.005, false, false),
        ("E", 0.2, 0.005, true, false),
        ("F", 0.1, 0.005, true, false),
        ("G", 0.4, 0.005, true, false),
        ("H", 0.2, 0.010, true, false),
        ("I", 0.2, 0.002, true, false),
        ("J", 0.2, 0.005, true, true),
    ];
    let a = case("A");
    for (name, speed, force, split, jam) in table {
        let c = case(name);
        assert_eq!(c.name, name);
        assert!(!c.description.is_empty() && !c.description.contains('\n'));
        assert_eq!(c.deployment.speed_mps, speed, "{name}");
        assert_eq!(c.thrust.force_n, force, "{name}");
        assert_eq!(c.deployment.split, split, "{name}");
        if jam {
            assert_eq!(
                c.jams,
                [Jam {
                    tether: 1,
                    time_s: 100.0,
                    thrust_off: Some(true),
                    release_s: None,
                }]
            );
        } else {
            assert!(c.jams.is_empty(), "{name}");
        }
        // Everything else is case A.
        let mut same = c.clone();
        same.name = a.name.clone();
        same.description = a.description.clone();
        same.deployment = a.deployment.clone();
        same.thrust = a.thrust.clone();
        same.jams.clear();
        assert_eq!(same, a, "{name} differs from A beyond Table 3");
        assert_eq!(c.deployment.element_length_m, 20.0);
        assert_eq!(c.deployment.max_element_ratio, 1.65);
    }
    let descriptions: std::collections::BTreeSet<_> = builtin_names()
        .iter()
        .map(|n| case(n).description)
        .collect();
    assert_eq!(
        descriptions.len(),
        builtin_names().len(),
        "descriptions must differ"
    );
}

#[test]
fn builtin_names_ignore_letter_case() {
    assert_eq!(case("e"), case("E"));
    assert_eq!(case(" j "), case("J"));
}

#[test]
fn unknown_builtin_lists_the_available_ones() {
    let e = builtin("K").unwrap_err();
    assert!(matches!(e, CaseError::UnknownCase { .. }));
    let text = e.to_string();
    assert!(text.contains('K') && text.contains("A, B, C"), "{text}");
    assert!(builtin_toml("nope").is_err());
}

#[test]
fn every_builtin_validates() {
    for name in builtin_names() {
        validate(&case(name)).unwrap_or_else(|e| panic!("{name}: {e}"));
    }
}

// ---------------------------------------------------------------------------------------------
// Writing and reading back

#[test]
fn every_builtin_round_trips_through_toml() {
    for name in builtin_names() {
        let text = builtin_toml(name).unwrap();
        assert_eq!(text, to_toml(&case(name)));
        let back = from_toml_str(&text, name).unwrap_or_else(|e| panic!("{name}: {e}\n{text}"));
        assert_eq!(back, case(name), "{name}");
        assert!(!text.contains('#'), "builtin TOML is comment-free");
    }
}

#[test]
fn builtin_toml_is_complete() {
    // Defaults are written out, so the text is the whole case.
    let text = builtin_toml("J").unwrap();
    for key in [
        "control = true",
        "initial_elements = 1",
        "prestretch = true",
        "gravity = true",
        "[thrust]",
        "[[jam]]",
        "mu_sun_m3ps2 = 1.3271244e20",
    ] {
        assert!(text.contains(key), "missing {key:?} in\n{text}");
    }
}

#[test]
fn optional_fields_round_trip() {
    let mut c = case("E");
    c.output.checkpoint_interval_s = Some(10.0);
    c.output.vtk_interval_s = Some(2.5);
    c.tether.initial_alpha_deg = None;
    c.tether.initial_beta_deg = Some(vec![1.0, -2.0, 3.5, 1e-300]);
    c.description = "quote \" backslash \\ tab \t newline \n é".into();
    c.spin.rate_degps = [f64::MIN_POSITIVE, -1e300, 0.1 + 0.2];
    c.jams = vec![
        Jam {
            tether: 2,
            time_s: 1.0,
            thrust_off: None,
            release_s: None,
        },
        Jam {
            tether: 4,
            time_s: 700.0,
            thrust_off: Some(false),
            release_s: None,
        },
    ];
    let back = from_toml_str(&to_toml(&c), "t").unwrap();
    assert_eq!(back, c);
}

#[test]
fn non_finite_values_are_written_and_read() {
    let mut c = case("A");
    c.thrust.force_n = f64::INFINITY;
    c.hub.mass_kg = f64::NAN;
    let back = from_toml_str(&to_toml(&c), "t").unwrap();
    assert_eq!(back.thrust.force_n, f64::INFINITY);
    assert!(back.hub.mass_kg.is_nan());
    assert!(validate(&back).is_err());
}

/// The key schema used for suggestions and ordering lists exactly the fields of `schema.rs`:
/// a case with every optional field present writes every key, and removing any one key the
/// case needs is reported on that key.
#[test]
fn key_schema_matches_the_structs() {
    let mut c = case("J");
    c.integrator.refresh = Some("cost".into());
    c.output.checkpoint_interval_s = Some(1.0);
    c.output.vtk_interval_s = Some(1.0);
    let text = to_toml(&c);
    let keys_written = text.lines().filter(|l| l.contains(" = ")).count();
    // 2 top level + hub 3 + orbit 3 + spin 4 + tether 12 + deployment 4 + thrust 1
    // + integrator 10 + output 3 + jam 3.
    assert_eq!(keys_written, 45, "\n{text}");
    // Serde and the key schema agree on what may be left out.
    let lines: Vec<&str> = text.lines().collect();
    for (i, line) in lines.iter().enumerate() {
        let Some((key, _)) = line.split_once(" = ") else {
            continue;
        };
        let without: String = lines
            .iter()
            .enumerate()
            .filter(|(j, _)| *j != i)
            .map(|(_, l)| format!("{l}\n"))
            .collect();
        let optional = [
            "description",
            "gravity",
            "control",
            "initial_alpha_deg",
            "initial_beta_deg",
            "initial_elements",
            "prestretch",
            "axial_damping",
            "step",
            "rtol",
            "atol",
            "dt_min_s",
            "dt_max_s",
            "refresh",
            "refresh_contraction",
            "refresh_cost",
            "unchecked_corrections",
            "max_elements",
            "checkpoint_interval_s",
            "vtk_interval_s",
            "thrust_off",
        ];
        match from_toml_str(&without, "t") {
            Ok(_) => assert!(optional.contains(&key), "{key} is required by serde"),
            Err(e) => {
                assert!(!optional.contains(&key), "{key} optional, got {e}");
                assert!(e.to_string().contains(key), "{e} does not name {key}");
            }
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Reading errors

#[test]
fn malformed_toml_gives_line_and_column() {
    let text = "name = \"A\"\n[hub]\nmass_kg = = 3\n";
    match from_toml_str(text, "bad.toml").unwrap_err() {
        e @ CaseError::Parse { .. } => {
            let CaseError::Parse {
                origin,
                line,
                column,
                message,
            } = &e
            else {
                unreachable!()
            };
            assert_eq!(origin, "bad.toml");
            assert_eq!((*line, *column), (3, 11));
            assert!(!message.is_empty());
            let text = e.to_string();
            assert!(
                text.contains("bad.toml") && text.contains("line 3, column 11"),
                "{text}"
            );
        }
        other => panic!("expected Parse, got {other:?}"),
    }
}

#[test]
fn parse_error_columns_count_characters() {
    let text = "description = \"ééé\" x\n";
    let CaseError::Parse { line, column, .. } = from_toml_str(text, "t").unwrap_err() else {
        panic!("expected a parse error");
    };
    assert_eq!(
        (line, column),
        (1, 21),
        "the `x` after three two-byte characters"
    );
}

#[test]
fn duplicate_key_is_a_parse_error() {
    let text = builtin_toml("A")
        .unwrap()
        .replace("radius_m = 2.0\n", "radius_m = 2.0\nradius_m = 3.0\n");
    let CaseError::Parse { line, .. } = from_toml_str(&text, "t").unwrap_err() else {
        panic!("expected a parse error");
    };
    assert_eq!(line, 7);
}

#[test]
fn unknown_key_suggests_the_closest() {
    let text = builtin_toml("A")
        .unwrap()
        .replace("density_kgpm3", "densty_kgpm3");
    let e = from_toml_str(&text, "t").unwrap_err();
    let CaseError::UnknownKey {
        key,
        section,
        suggestion,
    } = &e
    else {
        panic!("expected UnknownKey, got {e:?}");
    };
    assert_eq!(key, "densty_kgpm3");
    assert_eq!(section, "tether");
    assert_eq!(suggestion.as_deref(), Some("density_kgpm3"));
    let text = e.to_string();
    assert!(text.contains("densty_kgpm3") && text.contains("[tether]"));
    assert!(text.contains("did you mean `density_kgpm3`"), "{text}");
}

#[test]
fn unknown_keys_in_every_place() {
    let a = builtin_toml("A").unwrap();
    let j = builtin_toml("J").unwrap();
    let cases = [
        (
            a.replace("[tether]", "[tethr]"),
            "tethr",
            "",
            Some("tether"),
        ),
        (a.replace("name = ", "nme = "), "nme", "", Some("name")),
        (
            j.replace("time_s = 100.0", "tme_s = 100.0"),
            "tme_s",
            "jam",
            Some("time_s"),
        ),
        (a.replace("mass_kg", "mass"), "mass", "hub", Some("mass_kg")),
        (
            a.replace("[output]", "[output]\nfrobnicate = 1"),
            "frobnicate",
            "output",
            None,
        ),
    ];
    for (text, want_key, want_section, want_suggestion) in cases {
        match from_toml_str(&text, "t") {
            Err(CaseError::UnknownKey {
                key,
                section,
                suggestion,
            }) => {
                assert_eq!(key, want_key);
                assert_eq!(section, want_section);
                assert_eq!(suggestion.as_deref(), want_suggestion, "{key}");
            }
            other => panic!("{want_key}: expected UnknownKey, got {other:?}"),
        }
    }
}

#[test]
fn wrong_types_name_the_field() {
    let a = builtin_toml("A").unwrap();
    let cases = [
        (a.replace("count = 4", "count = 4.0"), "tether.count"),
        (a.replace("count = 4", "count = -4"), "tether.count"),
        (a.replace("count = 4", "count = \"4\""), "tether.count"),
        (
            a.replace("mass_kg = 400.0", "mass_kg = \"heavy\""),
            "hub.mass_kg",
        ),
        (a.replace("gravity = true", "gravity = 1"), "orbit.gravity"),
        (a.replace("name = \"A\"", "name = 3"), "name"),
        (
            a.replace("[1.141e-5, 0.0, 0.48]", "[0.0, 0.48]"),
            "spin.rate_degps",
        ),
        (
            a.replace("[1.141e-5, 0.0, 0.48]", "[0.0, true, 0.48]"),
            "spin.rate_degps[1]",
        ),
        (
            a.replace("[[2.0, 0.0, 0.0],", "[[2.0, 0.0],"),
            "tether.anchors_m[0]",
        ),
        (
            a.replace("max_iterations = 100", "max_iterations = 1e2"),
            "integrator.max_iterations",
        ),
        (
            a.replace("[thrust]\nforce_n = 0.0\n", "")
                .replace("name = \"A\"\n", "name = \"A\"\nthrust = 3\n"),
            "thrust",
        ),
        (a.replace("mass_kg = 400.0\n", ""), "hub.mass_kg"),
        (
            a.replace(
                "[hub]\nmass_kg = 400.0\nradius_m = 2.0\nheight_m = 2.0\n",
                "",
            ),
            "hub",
        ),
    ];
    for (text, field) in cases {
        match from_toml_str(&text, "t") {
            Err(e @ CaseError::Invalid { .. }) => {
                assert!(
                    matches!(&e, CaseError::Invalid { field: f, .. } if f == field),
                    "{e}"
                );
                assert!(e.to_string().starts_with(field), "{e}");
            }
            other => panic!("{field}: expected Invalid, got {other:?}"),
        }
    }
}

#[test]
fn integers_are_accepted_for_floats() {
    let text = builtin_toml("A")
        .unwrap()
        .replace("mass_kg = 400.0", "mass_kg = 400");
    assert_eq!(from_toml_str(&text, "t").unwrap().hub.mass_kg, 400.0);
}

#[test]
fn thrust_section_may_be_left_out() {
    let text = builtin_toml("A")
        .unwrap()
        .replace("[thrust]\nforce_n = 0.0\n", "");
    assert_eq!(from_toml_str(&text, "t").unwrap().thrust.force_n, 0.0);
}

#[test]
fn load_reads_files_and_names_missing_ones() {
    let dir = std::env::temp_dir().join(format!("esail-case-input-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let good = dir.join("good.toml");
    std::fs::write(&good, builtin_toml("D").unwrap()).unwrap();
    assert_eq!(load(&good).unwrap(), case("D"));
    assert_eq!(
        resolve(CaseSource::File(good.clone()), &sets(&["name=D2"]))
            .unwrap()
            .name,
        "D2"
    );

    let bad = dir.join("bad.toml");
    std::fs::write(&bad, "name = \"x\"\n[hub\n").unwrap();
    let e = load(&bad).unwrap_err();
    assert!(matches!(e, CaseError::Parse { line: 2, .. }), "{e:?}");
    assert!(e.to_string().contains("bad.toml"), "{e}");

    let missing = dir.join("missing.toml");
    let e = load(&missing).unwrap_err();
    assert!(matches!(e, CaseError::Io { .. }));
    assert!(e.to_string().contains("missing.toml"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}

// ---------------------------------------------------------------------------------------------
// --set

#[test]
fn set_good_values() {
    let c = with(
        "A",
        &[
            "tether.density_kgpm3=1.44",
            "spin.rate_degps=[0,0,0.5]",
            "name=\"x\"",
            "description=two words",
            "hub.mass_kg = 500",
            "orbit.gravity=false",
            "tether.initial_elements=8",
            "output.vtk_interval_s=2.0",
            "tether.initial_alpha_deg=[1.0, 2.0, 3.0, 4.0]",
            "jam=[{tether=1,time_s=100.0}]",
        ],
    );
    assert_eq!(c.tether.density_kgpm3, 1.44);
    assert_eq!(c.spin.rate_degps, [0.0, 0.0, 0.5]);
    assert_eq!(c.name, "x");
    assert_eq!(c.description, "two words");
    assert_eq!(c.hub.mass_kg, 500.0);
    assert!(!c.orbit.gravity);
    assert_eq!(c.tether.initial_elements, 8);
    assert_eq!(c.output.vtk_interval_s, Some(2.0));
    assert_eq!(c.tether.initial_alpha_deg, Some(vec![1.0, 2.0, 3.0, 4.0]));
    assert_eq!(
        c.jams,
        [Jam {
            tether: 1,
            time_s: 100.0,
            thrust_off: None,
            release_s: None,
        }]
    );
    validate(&c).unwrap();
}

#[test]
fn set_bare_word_is_a_string_and_later_sets_win() {
    assert_eq!(with("A", &["name=run7"]).name, "run7");
    assert_eq!(with("A", &["name=a", "name=b"]).name, "b");
    assert_eq!(with("B", &[]), case("B"));
}

#[test]
fn set_whole_section() {
    let c = with("A", &["hub={mass_kg=1.0, radius_m=1.0, height_m=3.0}"]);
    assert_eq!(c.hub.height_m, 3.0);
    assert_eq!(with("J", &["jam=[]"]).jams, []);
}

#[test]
fn set_bad_paths_and_values() {
    // (argument, text the message must contain)
    let cases = [
        ("tether.densty_kgpm3=1", "tether.density_kgpm3"),
        ("tethr.count=3", "tether.count"),
        ("nonsense", "KEY=VALUE"),
        ("=3", "dotted key"),
        ("hub..mass_kg=3", "dotted key"),
        ("hub.mass_kg.x=1", "hub.mass_kg"),
        ("jam.tether=1", "jam=[{tether=1,time_s=100.0}]"),
        ("tether.count=four", "tether.count"),
        ("tether.count=4.5", "tether.count"),
        ("hub.mass_kg=heavy", "hub.mass_kg"),
        ("spin.rate_degps=[1,2]", "spin.rate_degps"),
        ("spin.control=yes", "spin.control"),
        ("hub=3", "hub"),
        ("hub={mass_kg=1.0}", "hub.radius_m"),
        ("jam=[{tether=1,tim_s=3.0}]", "time_s"),
        ("jam=[3]", "jam[0]"),
        ("output.interval_s=[1]", "output.interval_s"),
    ];
    for (arg, needle) in cases {
        match apply_sets(case("A"), &sets(&[arg])) {
            Err(e @ CaseError::BadSet { .. }) => {
                let text = e.to_string();
                assert!(text.contains(arg), "{text:?} does not quote {arg:?}");
                assert!(
                    text.contains(needle),
                    "{text:?} does not contain {needle:?}"
                );
            }
            other => panic!("{arg}: expected BadSet, got {other:?}"),
        }
    }
}

#[test]
fn set_error_names_the_failing_argument() {
    let e = apply_sets(case("A"), &sets(&["name=ok", "hub.mas_kg=1"])).unwrap_err();
    let CaseError::BadSet { arg, .. } = &e else {
        panic!("{e:?}")
    };
    assert_eq!(arg, "hub.mas_kg=1");
    assert!(e.to_string().contains("hub.mass_kg"), "{e}");
}

#[test]
fn resolve_loads_sets_and_validates() {
    let c = resolve(
        CaseSource::Builtin("e".into()),
        &sets(&["thrust.force_n=0.004"]),
    )
    .unwrap();
    assert_eq!(c.thrust.force_n, 0.004);
    assert_eq!(c.name, "E");
    let e = resolve(CaseSource::Builtin("A".into()), &sets(&["hub.mass_kg=-1"])).unwrap_err();
    assert!(e.to_string().contains("hub.mass_kg"), "{e}");
    assert!(matches!(
        resolve(CaseSource::Builtin("Q".into()), &[]),
        Err(CaseError::UnknownCase { .. })
    ));
}

// ---------------------------------------------------------------------------------------------
// Validation: each rule, one bad value, the message names the field

#[test]
fn each_rule_rejects_a_bad_value_naming_the_field() {
    // (base case, overrides, field named)
    let cases: &[(&str, &[&str], &str)] = &[
        ("A", &["hub.mass_kg=0"], "hub.mass_kg"),
        ("A", &["hub.mass_kg=nan"], "hub.mass_kg"),
        ("A", &["hub.radius_m=-2"], "hub.radius_m"),
        ("A", &["hub.height_m=inf"], "hub.height_m"),
        ("A", &["orbit.radius_au=0"], "orbit.radius_au"),
        ("A", &["orbit.mu_sun_m3ps2=-1e20"], "orbit.mu_sun_m3ps2"),
        ("A", &["spin.rate_degps=[0,nan,0.48]"], "spin.rate_degps[1]"),
        ("A", &["spin.kp=-1"], "spin.kp"),
        ("A", &["spin.kd=-inf"], "spin.kd"),
        ("A", &["tether.count=0"], "tether.count"),
        ("A", &["tether.count=3"], "tether.anchors_m"),
        (
            "A",
            &["tether.anchors_m=[[2,0,0],[0,2,0],[-2,0,0],[0,0,2]]"],
            "tether.anchors_m[3]",
        ),
        (
            "A",
            &["tether.anchors_m=[[2,0,0],[0,2,0],[2,0,0],[0,-2,0]]"],
            "tether.anchors_m[2]",
        ),
        (
            "A",
            &["tether.anchors_m=[[2,0,0],[0,2,0],[-2,0,nan],[0,-2,0]]"],
            "tether.anchors_m[2][2]",
        ),
        ("A", &["tether.density_kgpm3=0"], "tether.density_kgpm3"),
        ("A", &["tether.diameter_m=-7e-5"], "tether.diameter_m"),
        (
            "A",
            &["tether.youngs_modulus_pa=0"],
            "tether.youngs_modulus_pa",
        ),
        (
            "A",
            &["tether.initial_length_m=0"],
            "tether.initial_length_m",
        ),
        (
            "A",
            &["tether.remote_unit_mass_kg=0"],
            "tether.remote_unit_mass_kg",
        ),
        (
            "A",
            &["tether.initial_alpha_deg=[0,0,0]"],
            "tether.initial_alpha_deg",
        ),
        (
            "A",
            &["tether.initial_alpha_deg=[0,90,0,0]"],
            "tether.initial_alpha_deg[1]",
        ),
        (
            "A",
            &["tether.initial_beta_deg=[0,0,-90,0]"],
            "tether.initial_beta_deg[2]",
        ),
        (
            "A",
            &["tether.initial_beta_deg=[0,0,0,nan]"],
            "tether.initial_beta_deg[3]",
        ),
        (
            "A",
            &["tether.initial_elements=0"],
            "tether.initial_elements",
        ),
        ("A", &["tether.axial_damping=nan"], "tether.axial_damping"),
        ("A", &["integrator.step=\"rk4\""], "integrator.step"),
        ("A", &["integrator.refresh=\"often\""], "integrator.refresh"),
        (
            "A",
            &["integrator.refresh=\"cost\"", "integrator.refresh_cost=0.5"],
            "integrator.refresh_cost",
        ),
        ("A", &["integrator.rtol=0"], "integrator.rtol"),
        ("A", &["integrator.rtol=inf"], "integrator.rtol"),
        ("A", &["integrator.rtol=nan"], "integrator.rtol"),
        ("A", &["integrator.rtol=-1e-6"], "integrator.rtol"),
        ("A", &["integrator.atol=0"], "integrator.atol"),
        ("A", &["integrator.atol=inf"], "integrator.atol"),
        ("A", &["integrator.atol=-1e-9"], "integrator.atol"),
        ("A", &["integrator.atol=nan"], "integrator.atol"),
        ("A", &["integrator.dt_min_s=0"], "integrator.dt_min_s"),
        (
            "A",
            &["integrator.refresh_contraction=0"],
            "integrator.refresh_contraction",
        ),
        (
            "A",
            &["integrator.refresh_contraction=1"],
            "integrator.refresh_contraction",
        ),
        (
            "A",
            &["integrator.refresh_contraction=nan"],
            "integrator.refresh_contraction",
        ),
        (
            "A",
            &["integrator.dt_min_s=2", "integrator.dt_max_s=1"],
            "integrator.dt_min_s",
        ),
        (
            "A",
            &["tether.initial_elements=100001"],
            "tether.initial_elements",
        ),
        ("A", &["deployment.speed_mps=nan"], "deployment.speed_mps"),
        (
            "A",
            &["deployment.element_length_m=0"],
            "deployment.element_length_m",
        ),
        (
            "A",
            &["deployment.max_element_ratio=1.0"],
            "deployment.max_element_ratio",
        ),
        (
            "A",
            &["deployment.max_elements=0"],
            "deployment.max_elements",
        ),
        (
            "A",
            &["tether.initial_elements=4", "deployment.max_elements=3"],
            "deployment.max_elements",
        ),
        ("A", &["thrust.force_n=inf"], "thrust.force_n"),
        ("A", &["integrator.dt_s=0"], "integrator.dt_s"),
        ("A", &["integrator.t_end_s=-1"], "integrator.t_end_s"),
        (
            "A",
            &[
                "integrator.dt_s=2",
                "integrator.t_end_s=1",
                "output.interval_s=2",
            ],
            "integrator.dt_s",
        ),
        ("A", &["integrator.tolerance=0"], "integrator.tolerance"),
        (
            "A",
            &["integrator.max_iterations=0"],
            "integrator.max_iterations",
        ),
        ("A", &["output.interval_s=1e-4"], "output.interval_s"),
        (
            "A",
            &["output.checkpoint_interval_s=1e-5"],
            "output.checkpoint_interval_s",
        ),
        ("A", &["output.vtk_interval_s=nan"], "output.vtk_interval_s"),
        ("J", &["jam=[{tether=0,time_s=100.0}]"], "jam[0].tether"),
        ("J", &["jam=[{tether=5,time_s=100.0}]"], "jam[0].tether"),
        (
            "J",
            &["jam=[{tether=1,time_s=1.0},{tether=2,time_s=0.0}]"],
            "jam[1].time_s",
        ),
        ("J", &["jam=[{tether=1,time_s=750.0}]"], "jam[0].time_s"),
        ("J", &["jam=[{tether=1,time_s=nan}]"], "jam[0].time_s"),
        ("E", &["thrust.law=\"pid\""], "thrust.law"),
        (
            "E",
            &["deployment.split_velocity=\"fast\""],
            "deployment.split_velocity",
        ),
        ("E", &["thrust.max_force_n=-0.01"], "thrust.max_force_n"),
        (
            "E",
            &["thrust.k_alpha_n_per_rad=inf"],
            "thrust.k_alpha_n_per_rad",
        ),
        (
            "E",
            &["deployment.target_length_m=10"],
            "deployment.target_length_m",
        ),
        (
            "E",
            &["deployment.target_length_m=5"],
            "deployment.target_length_m",
        ),
        ("E", &["deployment.ramp_s=-1"], "deployment.ramp_s"),
        ("A", &["name=\"\""], "name"),
        ("A", &["name=\"a/b\""], "name"),
        ("A", &["name=\"a b\""], "name"),
        ("A", &["name=\"..\""], "name"),
        ("A", &["name=\"é\""], "name"),
    ];
    for (base, overrides, field) in cases {
        assert_invalid(&with(base, overrides), field);
    }
}

#[test]
fn a_bad_reel_in_or_schedule_is_refused_by_name() {
    let cases: &[(&str, &[&str], &str)] = &[
        // A reel-in needs the length it stops at, below the initial length.
        (
            "B",
            &["deployment.speed_mps=-0.2"],
            "deployment.min_length_m",
        ),
        (
            "B",
            &["deployment.speed_mps=-0.2", "deployment.min_length_m=10"],
            "deployment.min_length_m",
        ),
        (
            "B",
            &["deployment.speed_mps=-0.2", "deployment.min_length_m=12"],
            "deployment.min_length_m",
        ),
        (
            "B",
            &["deployment.schedule=[[0,0.2],[100,-0.2]]"],
            "deployment.min_length_m",
        ),
        // Times that do not increase, or start before 0; speeds that are not finite.
        (
            "B",
            &["deployment.schedule=[[0,0.2],[10,0.1],[10,0.3]]"],
            "deployment.schedule",
        ),
        (
            "B",
            &["deployment.schedule=[[0,0.2],[10,0.1],[5,0.3]]"],
            "deployment.schedule",
        ),
        (
            "B",
            &["deployment.schedule=[[-1,0.2]]"],
            "deployment.schedule",
        ),
        ("B", &["deployment.schedule=[]"], "deployment.schedule"),
        (
            "B",
            &["deployment.schedule=[[0,0.2],[10,nan]]"],
            "deployment.schedule[1][1]",
        ),
        (
            "B",
            &["deployment.schedule=[[0,0.2],[10,inf]]"],
            "deployment.schedule[1][1]",
        ),
        (
            "B",
            &["deployment.schedule=[[0,0.2],[inf,0.2]]"],
            "deployment.schedule[1][0]",
        ),
        (
            "B",
            &["deployment.tether_schedule=[{tether=2,schedule=[[0,0.2],[0,0.1]]}]"],
            "deployment.tether_schedule[0].schedule",
        ),
        (
            "B",
            &["deployment.tether_schedule=[{tether=2,schedule=[[0,-inf]]}]"],
            "deployment.tether_schedule[0].schedule[0][1]",
        ),
        (
            "B",
            &["deployment.tether_schedule=[{tether=5,schedule=[[0,0.1]]}]"],
            "deployment.tether_schedule[0].tether",
        ),
        // Merges below max_element_ratio - 1 of L_s, or a split would call for one.
        (
            "retrieve-160m",
            &["deployment.min_element_ratio=0.7"],
            "deployment.min_element_ratio",
        ),
        (
            "retrieve-160m",
            &["deployment.min_element_ratio=0"],
            "deployment.min_element_ratio",
        ),
    ];
    for (base, overrides, field) in cases {
        assert_invalid(&with(base, overrides), field);
    }
    // What is allowed: a ramp beside a schedule (with a warning: the schedule has its own),
    // a reel-in to above zero, a schedule that reels out only without a minimum, one
    // tether's own schedule.
    let ramped = with(
        "B",
        &["deployment.schedule=[[0,0.2]]", "deployment.ramp_s=10"],
    );
    validate(&ramped).unwrap();
    assert!(
        esail::case::warnings(&ramped)
            .iter()
            .any(|w| w.contains("deployment.ramp_s"))
    );
    for ok in [
        &["deployment.speed_mps=-0.2", "deployment.min_length_m=0.5"][..],
        &["deployment.schedule=[[5,0.2],[10,0.1]]"],
        &[
            "deployment.tether_schedule=[{tether=2,schedule=[[0,-0.1]]}]",
            "deployment.min_length_m=5",
        ],
    ] {
        let c = with("B", ok);
        validate(&c).unwrap_or_else(|e| panic!("{ok:?}: {e}"));
        assert_eq!(from_toml_str(&to_toml(&c), "B").unwrap(), c, "{ok:?}");
    }
    // The array-of-tables form in a case file is the same as the inline one.
    let text = format!(
        "{}\n[[deployment.tether_schedule]]\ntether = 2\nschedule = [[0.0, -0.1]]\n",
        to_toml(&with("B", &["deployment.min_length_m=5"]))
    );
    let c = from_toml_str(&text, "B").unwrap();
    assert_eq!(c.deployment.schedule_of(1), Some(&[[0.0, -0.1]][..]));
    assert_eq!(c.deployment.schedule_of(0), None);
    validate(&c).unwrap();
}

#[test]
fn boundary_values_that_are_allowed() {
    let c = with(
        "J",
        &[
            "spin.kp=0",
            "spin.kd=0",
            "deployment.speed_mps=0",
            "thrust.force_n=-0.01",
            "integrator.dt_s=750",
            "output.interval_s=750",
            "integrator.max_iterations=1",
            "tether.initial_elements=100000",
            "tether.initial_alpha_deg=[89.9,-89.9,0,0]",
            "tether.anchors_m=[[2,0,5],[0,2,-1],[-2,0,0],[0,1e-6,0]]",
            "jam=[{tether=4,time_s=749.9}]",
            "name=\"Run_1.v-2\"",
        ],
    );
    validate(&c).unwrap();
}

// ---------------------------------------------------------------------------------------------
// No input panics

/// One edit of a case file's text.
#[derive(Debug, Clone)]
enum Edit {
    /// Overwrite the byte at this (wrapped) position with an ASCII character.
    Replace(usize, u8),
    Insert(usize, u8),
    Delete(usize),
    DeleteLine(usize),
    /// Swap the values of two `key = value` lines.
    SwapValues(usize, usize),
}

/// ASCII characters that matter to TOML, so that edits make interesting near-misses.
const INTERESTING: &[u8] = b"[]{}=\".,#'\n 0123456789-+_eE.aznif";

fn edit() -> impl Strategy<Value = Edit> {
    let ch = prop::sample::select(INTERESTING);
    prop_oneof![
        (any::<usize>(), ch.clone()).prop_map(|(i, c)| Edit::Replace(i, c)),
        (any::<usize>(), ch).prop_map(|(i, c)| Edit::Insert(i, c)),
        any::<usize>().prop_map(Edit::Delete),
        any::<usize>().prop_map(Edit::DeleteLine),
        (any::<usize>(), any::<usize>()).prop_map(|(i, j)| Edit::SwapValues(i, j)),
    ]
}

fn apply_edit(text: &str, edit: &Edit) -> String {
    // The builtin text is ASCII and every edit keeps it so: byte edits are safe.
    let mut bytes = text.as_bytes().to_vec();
    match *edit {
        Edit::Replace(i, c) if !bytes.is_empty() => {
            let n = bytes.len();
            bytes[i % n] = c;
        }
        Edit::Insert(i, c) => bytes.insert(i % (bytes.len() + 1), c),
        Edit::Delete(i) if !bytes.is_empty() => {
            let n = bytes.len();
            bytes.remove(i % n);
        }
        Edit::DeleteLine(i) => {
            let mut lines: Vec<&str> = text.lines().collect();
            if !lines.is_empty() {
                let n = lines.len();
                lines.remove(i % n);
            }
            return lines.join("\n");
        }
        Edit::SwapValues(i, j) => {
            let mut lines: Vec<String> = text.lines().map(String::from).collect();
            let assigns: Vec<usize> = (0..lines.len())
                .filter(|&k| lines[k].contains(" = "))
                .collect();
            if !assigns.is_empty() {
                let (a, b) = (assigns[i % assigns.len()], assigns[j % assigns.len()]);
                let (ka, va) = lines[a]
                    .split_once(" = ")
                    .map(|(k, v)| (k.to_string(), v.to_string()))
                    .unwrap();
                let (kb, vb) = lines[b]
                    .split_once(" = ")
                    .map(|(k, v)| (k.to_string(), v.to_string()))
                    .unwrap();
                lines[a] = format!("{ka} = {vb}");
                lines[b] = format!("{kb} = {va}");
            }
            return lines.join("\n");
        }
        _ => {}
    }
    String::from_utf8(bytes).expect("edits keep the text ASCII")
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    /// Mangled case files are read and validated without panicking; an error always has a
    /// message, and a parse error a position inside the text.
    #[test]
    fn mangled_case_text_never_panics(
        name in prop::sample::select(builtin_names()),
        edits in prop::collection::vec(edit(), 1..6),
    ) {
        let mut text = builtin_toml(name).unwrap();
        for e in &edits {
            text = apply_edit(&text, e);
        }
        match from_toml_str(&text, "mangled") {
            Ok(case) => {
                let _ = validate(&case);
                // What was read is written back and read again to the same case.
                if !has_nan(&case) {
                    prop_assert_eq!(from_toml_str(&to_toml(&case), "again").unwrap(), case);
                }
            }
            Err(e) => {
                prop_assert!(!e.to_string().is_empty());
                if let CaseError::Parse { line, column, .. } = e {
                    prop_assert!(line >= 1 && line <= text.lines().count() + 1);
                    prop_assert!(column >= 1);
                }
            }
        }
    }

    /// Any f64, finite or not, set into any numeric key is either accepted or refused with an
    /// error, never a panic.
    #[test]
    fn random_numbers_in_numeric_keys_never_panic(
        name in prop::sample::select(builtin_names()),
        picks in prop::collection::vec(
            (prop::sample::select(NUMERIC_KEYS), number()),
            1..4,
        ),
    ) {
        let overrides: Vec<String> = picks
            .iter()
            .map(|(key, x)| format!("{key}={}", toml_number(*x, key)))
            .collect();
        match apply_sets(case(name), &overrides) {
            Ok(c) => {
                if let Err(e) = validate(&c) {
                    prop_assert!(matches!(e, CaseError::Invalid { .. }), "{:?}", e);
                }
            }
            Err(e) => prop_assert!(matches!(e, CaseError::BadSet { .. }), "{:?}", e),
        }
    }
}

fn has_nan(case: &Case) -> bool {
    to_toml(case).contains("nan")
}

/// Every key that holds numbers (arrays included).
const NUMERIC_KEYS: &[&str] = &[
    "hub.mass_kg",
    "hub.radius_m",
    "hub.height_m",
    "orbit.radius_au",
    "orbit.mu_sun_m3ps2",
    "spin.rate_degps",
    "spin.kp",
    "spin.kd",
    "tether.count",
    "tether.anchors_m",
    "tether.density_kgpm3",
    "tether.diameter_m",
    "tether.youngs_modulus_pa",
    "tether.initial_length_m",
    "tether.remote_unit_mass_kg",
    "tether.initial_alpha_deg",
    "tether.initial_beta_deg",
    "tether.initial_elements",
    "tether.axial_damping",
    "deployment.speed_mps",
    "deployment.element_length_m",
    "deployment.max_element_ratio",
    "thrust.force_n",
    "integrator.dt_s",
    "integrator.t_end_s",
    "integrator.tolerance",
    "integrator.max_iterations",
    "integrator.rtol",
    "integrator.atol",
    "integrator.dt_min_s",
    "integrator.dt_max_s",
    "integrator.refresh_contraction",
    "integrator.refresh_cost",
    "output.interval_s",
    "output.checkpoint_interval_s",
    "output.vtk_interval_s",
];

/// Ordinary, tiny, huge, negative, zero and non-finite numbers.
fn number() -> impl Strategy<Value = f64> {
    prop_oneof![
        -1e3..1e3f64,
        any::<f64>(),
        prop::sample::select(vec![
            0.0,
            -0.0,
            1.0,
            4.0,
            -1.0,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::MAX,
            f64::MIN,
            f64::MIN_POSITIVE,
            1e300,
            -1e300,
            5e-324,
            9.3e18,
        ]),
    ]
}

/// `x` as a TOML value for `key`: an integer where it is integral (so integer keys can take
/// it), an array of 3 for vectors, an array of arrays for the anchors.
fn toml_number(x: f64, key: &str) -> String {
    let scalar = if x.is_nan() {
        "nan".to_string()
    } else if x.is_infinite() {
        if x > 0.0 { "inf" } else { "-inf" }.to_string()
    } else if x.fract() == 0.0 && x.abs() < 1e19 {
        format!("{x:.0}")
    } else {
        format!("{x:e}")
    };
    match key {
        "spin.rate_degps" => format!("[{scalar}, 0.0, 0.48]"),
        "tether.initial_alpha_deg" | "tether.initial_beta_deg" => {
            format!("[{scalar}, 0.0, 0.0, 0.0]")
        }
        "tether.anchors_m" => format!("[[{scalar}, 0, 0], [0, 2, 0], [-2, 0, 0], [0, -2, 0]]"),
        _ => scalar,
    }
}

// ---------------------------------------------------------------------------------------------
// Input that used to slip through, and what `esail case` / `esail keys` print

#[test]
fn long_names_tiny_tolerances_and_off_step_intervals_are_refused() {
    assert_invalid(&with("A", &[&format!("name={}", "x".repeat(101))]), "name");
    validate(&with("A", &[&format!("name={}", "x".repeat(100))])).unwrap();
    assert_invalid(
        &with("A", &["integrator.tolerance=1e-30"]),
        "integrator.tolerance",
    );
    validate(&with("A", &["integrator.tolerance=1e-14"])).unwrap();
    // With a fixed step, outputs fall on steps: 0.0007 s at dt 0.0005 s is refused.
    for key in [
        "output.interval_s",
        "output.geometry_interval_s",
        "output.vtk_interval_s",
        "output.checkpoint_interval_s",
    ] {
        assert_invalid(&with("A", &[&format!("{key}=0.0007")]), key);
        validate(&with("A", &[&format!("{key}=0.001")])).unwrap();
    }
}

#[test]
fn set_messages_say_what_is_wrong() {
    let message = |arg: &str| {
        apply_sets(case("A"), &sets(&[arg]))
            .unwrap_err()
            .to_string()
    };
    assert!(message("integrator.dt_s=1e400").contains("out of range"));
    let m = message("tether.initial_elements=-1");
    assert!(m.contains("1 to 100000"), "{m}");
    // Unknown keys list what is allowed there, as in a case file.
    let m = message("foo=3");
    assert!(m.contains("integrator") && m.contains("esail keys"), "{m}");
    let m = message("output.foo=1");
    assert!(m.contains("interval_s") && m.contains("[output]"), "{m}");
}

#[test]
fn commented_case_files_read_back_and_their_optional_keys_can_be_uncommented() {
    for name in builtin_names() {
        let c = case(name);
        let text = to_toml_commented(&c);
        assert_eq!(from_toml_str(&text, name).unwrap(), c, "{name}");
        // Uncomment every commented-out `key = value` line of a section: still a valid case.
        let lines: Vec<&str> = text.lines().collect();
        let uncommented: String = lines
            .iter()
            .enumerate()
            .map(|(i, l)| {
                let optional = i > 0 && lines[i - 1].ends_with("(optional)");
                match l.strip_prefix("# ") {
                    Some(rest) if optional => format!("{rest}\n"),
                    _ => format!("{l}\n"),
                }
            })
            .collect();
        let back = from_toml_str(&uncommented, name).unwrap();
        assert!(back.output.checkpoint_interval_s.is_some(), "{name}");
        validate(&back).unwrap();
    }
    assert!(to_toml_commented(&case("A")).contains("# checkpoint_interval_s = "));
}

#[test]
fn the_key_table_lists_every_settable_key() {
    let table = keys_table();
    let c = case("J");
    let text = to_toml(&c);
    let mut section = String::new();
    for line in text.lines() {
        if let Some(s) = line.strip_prefix('[') {
            section = s.trim_matches(|c| c == '[' || c == ']').to_string();
        } else if let Some((key, _)) = line.split_once(" = ") {
            let path = if section.is_empty() {
                key.to_string()
            } else {
                format!("{section}.{key}")
            };
            assert!(
                table.lines().any(|l| l.starts_with(&format!("{path} "))),
                "{path} missing from esail keys"
            );
        }
    }
}

#[test]
fn fixed_steps_refresh_by_cost_and_adaptive_ones_by_contraction_unless_a_case_says_otherwise() {
    for name in esail::case::builtin_names() {
        let c = case(name);
        assert!(c.integrator.refresh.is_none(), "{name}");
        assert_eq!(
            c.integrator.refresh_by_cost(),
            !c.integrator.adaptive(),
            "{name}"
        );
    }
    let mut c = case("A");
    assert!(esail::case::warnings(&c).is_empty());
    c.integrator.step = "adaptive".into();
    assert!(
        !c.integrator.refresh_by_cost(),
        "the adaptive step's default"
    );
    // Unset, the rule whose parameter is given.
    c.integrator.refresh_cost = Some(8.0);
    assert!(c.integrator.refresh_by_cost());
    c.integrator.step = "fixed".into();
    c.integrator.refresh_cost = None;
    c.integrator.refresh_contraction = Some(1e-4);
    assert!(!c.integrator.refresh_by_cost());
    // A parameter of the rule not in force is named in a warning.
    c.integrator.refresh = Some("cost".into());
    let w = esail::case::warnings(&c);
    assert!(
        w.len() == 1 && w[0].contains("integrator.refresh_contraction"),
        "{w:?}"
    );
    c.integrator.refresh = Some("contraction".into());
    c.integrator.refresh_cost = Some(8.0);
    let w = esail::case::warnings(&c);
    assert!(
        w.len() == 1 && w[0].contains("integrator.refresh_cost"),
        "{w:?}"
    );
}

#[test]
fn fine_unstretched_tethers_refreshing_by_contraction_are_told_about_the_cost_rule() {
    // Case A's 10 m tethers: one element resolves its axial vibration at the paper's dt,
    // sixteen do not. Only the unstretched, undamped start switches between slack and taut.
    let mut c = case("A");
    c.integrator.refresh = Some("contraction".into());
    c.tether.prestretch = false;
    assert!(esail::case::warnings(&c).is_empty(), "one element a tether");
    c.tether.initial_elements = 16;
    let w = esail::case::warnings(&c);
    assert!(
        w.len() == 1 && w[0].contains("integrator.refresh = \"cost\""),
        "{w:?}"
    );
    // A coefficient far below critical damps as little as none.
    c.tether.axial_damping = 1e-9;
    assert_eq!(esail::case::warnings(&c).len(), 1);
    c.tether.axial_damping = 0.0;
    for quiet in [
        |c: &mut esail::case::Case| c.integrator.refresh = Some("cost".into()),
        |c: &mut esail::case::Case| c.tether.prestretch = true,
        |c: &mut esail::case::Case| c.tether.axial_damping = -0.8,
        |c: &mut esail::case::Case| c.integrator.step = "adaptive".into(),
        // A coefficient (N s) of at least half the elements' critical damping.
        |c: &mut esail::case::Case| c.tether.axial_damping = 1.0,
    ] {
        let mut d = c.clone();
        quiet(&mut d);
        assert!(esail::case::warnings(&d).is_empty(), "{d:?}");
    }
}

#[test]
fn absurd_values_are_refused_naming_the_key() {
    // A tolerance that accepts any step.
    assert_invalid(
        &with("A", &["integrator.tolerance=1e300"]),
        "integrator.tolerance",
    );
    assert_invalid(
        &with("A", &["integrator.tolerance=1e-3"]),
        "integrator.tolerance",
    );
    // A drum stops once.
    let twice = with(
        "J",
        &["jam=[{tether=1,time_s=100.0},{tether=2,time_s=50.0},{tether=1,time_s=200.0}]"],
    );
    assert_invalid(&twice, "jam[2].tether");
    assert!(
        validate(&with(
            "J",
            &["jam=[{tether=1,time_s=100.0},{tether=2,time_s=50.0}]"]
        ))
        .is_ok()
    );
    // A sail with no pre-stretched equilibrium would start past the wrap.
    for set in [
        "tether.youngs_modulus_pa=1e-300",
        "tether.initial_length_m=1e12",
        "spin.rate_degps=[0,0,1e6]",
    ] {
        let c = with("A", &[set]);
        assert_invalid(&c, "tether.prestretch");
        let key = set.split('=').next().unwrap().replace("[0,0,1e6]", "");
        let message = validate(&c).unwrap_err().to_string();
        assert!(
            message.contains(&key) && message.contains("past the wrap"),
            "{message}"
        );
        let mut unstretched = c.clone();
        unstretched.tether.prestretch = false;
        assert!(validate(&unstretched).is_ok(), "{set} unstretched");
    }
}

#[test]
fn an_integer_too_large_for_toml_is_too_large_not_a_string() {
    for arg in [
        "tether.count=99999999999999999999",
        "spin.rate_degps=[0,0,99999999999999999999]",
    ] {
        let e = apply_sets(case("A"), &sets(&[arg]))
            .unwrap_err()
            .to_string();
        assert!(e.contains("too large") && !e.contains("string"), "{e}");
    }
    let text = esail::case::builtin_toml("A")
        .unwrap()
        .replace("count = 4", "count = 99999999999999999999");
    let e = esail::case::from_toml_str(&text, "big.toml")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("integer 99999999999999999999 is too large"),
        "{e}"
    );
}

#[test]
fn keys_a_case_does_not_use_and_anchors_inside_the_hub_are_warned_about() {
    let warns = |c: &Case, needle: &str| {
        let w = esail::case::warnings(c);
        assert!(
            w.iter().any(|w| w.contains(needle)),
            "no `{needle}` in {w:?}"
        );
    };
    for name in esail::case::builtin_names() {
        let w = esail::case::warnings(&case(name));
        assert!(w.is_empty(), "{name}: {w:?}");
    }
    for key in [
        "rtol=1e-3",
        "atol=1e-3",
        "dt_min_s=1e-6",
        "dt_max_s=1.0",
        "error_norm=\"full\"",
    ] {
        let c = with("A", &[&format!("integrator.{key}")]);
        warns(
            &c,
            &format!("integrator.{} = ", key.split('=').next().unwrap()),
        );
        warns(&c, "is not used by integrator.step = \"fixed\"");
        let mut adaptive = c.clone();
        adaptive.integrator.step = "adaptive".into();
        assert!(
            esail::case::warnings(&adaptive).is_empty(),
            "{key} adaptive"
        );
    }
    let inside = with(
        "A",
        &["tether.anchors_m=[[1.5,0,0],[0,2,0],[-2,0,0],[0,-2,0]]"],
    );
    warns(
        &inside,
        "tether.anchors_m[0] = [1.5, 0.0, 0.0] lies 1.5 m from the spin axis, inside the hub",
    );
    warns(
        &with(
            "A",
            &["spin.rate_degps=[0,0,20000]", "tether.prestretch=false"],
        ),
        "deg per step",
    );
}
