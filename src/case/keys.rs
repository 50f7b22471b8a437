//! The key schema: every key a case file may hold, section by section, with its TOML kind.
//!
//! A parsed `toml::Table` is walked against it before serde sees the text, so that a misspelt
//! key gets a "did you mean" and a value of the wrong type names its dotted field. The same
//! table orders the keys when a case is written back out ([`super::to_toml`]).
//!
//! It must list exactly the fields of `schema.rs`; `tests/case_input.rs` checks that every
//! serialized key is listed and every listed key is serialized.

use super::CaseError;
use toml::{Table, Value};

/// What TOML value a key takes.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Kind {
    /// A float; a TOML integer is accepted too (`mass_kg = 400`).
    Float,
    /// A non-negative integer (`usize` in the schema).
    UInt,
    Bool,
    Str,
    /// An array of floats, of exactly this length when given.
    Floats(Option<usize>),
    /// One float, or an array of them (one per tether).
    FloatOrFloats,
    /// An array of arrays of this many floats (`[x, y, z]` points, `[from, to]` arcs).
    Tuples(usize),
    /// A table (`[hub]`).
    Table(&'static [Key]),
    /// An array of tables (`[[jam]]`).
    Tables(&'static [Key]),
}

/// The allowed values of a key (of each element, for arrays): what `esail keys` prints and
/// what [`check_tree`] and [`super::validate`] enforce, so the two cannot drift apart.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Range {
    /// No numeric rule (booleans, free strings, tables).
    Any,
    /// Any finite number.
    Finite,
    /// `> 0` and finite.
    Positive,
    /// `>= 0` and finite.
    NonNegative,
    /// `>= x` and finite.
    AtLeast(f64),
    /// `> x` and finite.
    Above(f64),
    /// Inclusive `[lo, hi]`.
    Between(f64, f64),
    /// Exclusive `(lo, hi)`.
    Inside(f64, f64),
    /// `[lo, hi)`.
    UpTo(f64, f64),
    /// One of these strings.
    OneOf(&'static [&'static str]),
}

impl Range {
    /// Words for the range (`> 0`, `1 to 10000`).
    pub(crate) fn describe(self) -> String {
        match self {
            Range::Any => String::new(),
            Range::Finite => "finite".into(),
            Range::Positive => "> 0".into(),
            Range::NonNegative => ">= 0".into(),
            Range::AtLeast(x) => format!(">= {x:e}").replace("e0", ""),
            Range::Above(x) => format!("> {x}"),
            Range::Between(lo, hi) => format!("{} to {}", number(lo), number(hi)),
            Range::Inside(lo, hi) => format!("strictly between {lo} and {hi}"),
            Range::UpTo(lo, hi) => format!(">= {} and < {}", number(lo), number(hi)),
            Range::OneOf(words) => words
                .iter()
                .map(|w| format!("\"{w}\""))
                .collect::<Vec<_>>()
                .join(" or "),
        }
    }

    /// `Err(message)` when `x` is outside the range.
    pub(crate) fn check(self, x: f64) -> Result<(), String> {
        if matches!(self, Range::Any | Range::OneOf(_)) {
            return Ok(());
        }
        if !x.is_finite() {
            return Err(format!("must be a finite number, found {x}"));
        }
        let ok = match self {
            Range::Any | Range::Finite | Range::OneOf(_) => true,
            Range::Positive => x > 0.0,
            Range::NonNegative => x >= 0.0,
            Range::AtLeast(lo) => x >= lo,
            Range::Above(lo) => x > lo,
            Range::Between(lo, hi) => (lo..=hi).contains(&x),
            Range::Inside(lo, hi) => x > lo && x < hi,
            Range::UpTo(lo, hi) => x >= lo && x < hi,
        };
        if ok {
            Ok(())
        } else {
            Err(format!("must be {}, found {}", self.describe(), number(x)))
        }
    }

    /// `Err(message)` when the string `s` is not allowed.
    pub(crate) fn check_str(self, s: &str) -> Result<(), String> {
        match self {
            Range::OneOf(words) if !words.contains(&s) => {
                Err(format!("must be {}, found {s:?}", self.describe()))
            }
            _ => Ok(()),
        }
    }
}

/// One key of a section. Add a key with one line: `req(name, kind)` or `opt(name, kind)`,
/// then `.unit(..)`, `.range(..)`, `.default(..)` (optional keys: what serde supplies when
/// absent) and `.means(..)` (one line for `esail keys` and the comments of `esail case`).
#[derive(Debug)]
pub(crate) struct Key {
    pub name: &'static str,
    pub kind: Kind,
    /// Absent means an error (otherwise serde supplies the default).
    pub required: bool,
    pub unit: &'static str,
    pub range: Range,
    /// The value used when an optional key is absent, as text ("off": no such output).
    pub default: &'static str,
    pub meaning: &'static str,
}

const fn req(name: &'static str, kind: Kind) -> Key {
    Key {
        name,
        kind,
        required: true,
        unit: "",
        range: Range::Any,
        default: "",
        meaning: "",
    }
}

const fn opt(name: &'static str, kind: Kind) -> Key {
    Key {
        required: false,
        ..req(name, kind)
    }
}

impl Key {
    const fn unit(self, unit: &'static str) -> Self {
        Key { unit, ..self }
    }
    const fn range(self, range: Range) -> Self {
        Key { range, ..self }
    }
    const fn default(self, default: &'static str) -> Self {
        Key { default, ..self }
    }
    const fn means(self, meaning: &'static str) -> Self {
        Key { meaning, ..self }
    }
}

use Range::{AtLeast, Finite, NonNegative, Positive};

/// Newton cannot get the residual of these equations much below 1e-14 in double precision
/// (measured: at 1e-15 cases A and E need up to 23 iterations a step, 100x slower).
pub(crate) const MIN_TOLERANCE: f64 = 1e-14;

/// Newton's tolerance at most: case A's step starts Newton from a residual of about 1e-3, so a
/// tolerance within a few orders of that accepts a step barely solved (1e300 accepted any).
pub(crate) const MAX_TOLERANCE: f64 = 1e-6;

/// Most elements a tether may start with (20 km at 0.2 m; the set-up is linear in it).
pub(crate) const MAX_INITIAL_ELEMENTS: f64 = 100_000.0;

const HUB: &[Key] = &[
    req("mass_kg", Kind::Float)
        .unit("kg")
        .range(Positive)
        .means("hub mass"),
    req("radius_m", Kind::Float)
        .unit("m")
        .range(Positive)
        .means("hub cylinder radius"),
    req("height_m", Kind::Float)
        .unit("m")
        .range(Positive)
        .means("hub cylinder height along body z"),
];

const ORBIT: &[Key] = &[
    req("radius_au", Kind::Float)
        .unit("AU")
        .range(Positive)
        .means("radius of the circular heliocentric orbit; the semi-major axis of an elliptic one"),
    req("mu_sun_m3ps2", Kind::Float)
        .unit("m^3/s^2")
        .range(Positive)
        .means("the Sun's gravitational parameter"),
    opt("gravity", Kind::Bool)
        .default("true")
        .means("false: no solar gravity at all (for checks)"),
    opt("eccentricity", Kind::Float)
        .range(Range::UpTo(0.0, 1.0))
        .default("0")
        .means("eccentricity of the starting orbit (0: circular, the paper's)"),
    opt("true_anomaly_deg", Kind::Float)
        .unit("deg")
        .range(Range::Between(-360.0, 360.0))
        .default("0")
        .means("true anomaly at t = 0: the hub starts on +X_g, the perihelion this far behind it"),
    opt("rectify_m", Kind::Float)
        .unit("m")
        .range(Positive)
        .default("1e5")
        .means("re-base the Encke reference on the osculating orbit of the centre of mass when that is this far from it, so that stored positions keep their resolution; outputs stay relative to the case's orbit"),
];

const SPIN: &[Key] = &[
    req("rate_degps", Kind::Floats(Some(3)))
        .unit("deg/s")
        .range(Finite)
        .means("initial and desired hub body rate [x, y, z]"),
    req("kp", Kind::Float)
        .range(NonNegative)
        .means("proportional gain of the PD spin controller (diagonal)"),
    req("kd", Kind::Float)
        .range(NonNegative)
        .means("derivative gain of the PD spin controller (diagonal)"),
    opt("control", Kind::Bool)
        .default("true")
        .means("false: no control torque at all (kp = kd = 0 does the same)"),
    opt("sail_angle_deg", Kind::Float)
        .unit("deg")
        .range(Range::Between(-89.0, 89.0))
        .default("0")
        .means("spin axis turned from the Sun line about the orbit normal (> 0: towards the orbital motion, a prograde transverse E-sail thrust), initially and in the controller's desired attitude (held as spin.hold says); edge-on, 90 deg, is out: a quarter turn in, the hub's zyx Euler angles (the paper's) reach pitch 90 deg, where they are singular"),
    opt("hold", Kind::Str)
        .range(Range::OneOf(&["inertial", "sunline"]))
        .default("\"inertial\"")
        .means("inertial: the desired attitude turns at rate_degps alone (the paper's); sunline: it also turns about the orbit normal at the orbit's rate, holding the sail angle against the turning Sun line (the hub starts at rate_degps plus that rate: leave the orbit rate out of rate_degps)"),
];

const TETHER: &[Key] = &[
    req("count", Kind::UInt).range(AtLeast(1.0)).means("number of tethers"),
    req("anchors_m", Kind::Tuples(3)).unit("m").range(Finite).means("anchor of each tether on the hub, body frame, one [x, y, z] per tether, off the spin axis"),
    req("density_kgpm3", Kind::Float).unit("kg/m^3").range(Positive).means("tether material density"),
    req("diameter_m", Kind::Float).unit("m").range(Positive).means("tether wire diameter"),
    req("youngs_modulus_pa", Kind::Float).unit("Pa").range(Positive).means("Young's modulus of the tether"),
    req("initial_length_m", Kind::Float).unit("m").range(Positive).means("unstretched length each tether starts with"),
    req("remote_unit_mass_kg", Kind::Float).unit("kg").range(Positive).means("mass at each tether's tip"),
    opt("initial_alpha_deg", Kind::Floats(None)).unit("deg").range(Range::Inside(-90.0, 90.0)).default("0 for every tether").means("initial in-plane angle of each tether from radial, one per tether"),
    opt("initial_beta_deg", Kind::Floats(None)).unit("deg").range(Range::Inside(-90.0, 90.0)).default("0 for every tether").means("initial out-of-plane angle of each tether, one per tether"),
    opt("initial_elements", Kind::UInt).range(Range::Between(1.0, MAX_INITIAL_ELEMENTS)).default("1").means("equal elements each tether starts with"),
    opt("prestretch", Kind::Bool).default("true").means("start at the relative equilibrium of the spinning sail"),
    opt("axial_damping", Kind::Float).unit("N s").range(Finite).default("0.0").means("Kelvin-Voigt axial damping while taut: c if >= 0, minus a fraction zeta of critical damping if < 0 (MoorDyn's BA/-zeta: c = zeta ell sqrt(EA mu), ell the element's unstretched length)"),
    opt("override", Kind::Tables(OVERRIDE)).default("none (all tethers alike)").means("tethers that differ: [[tether.override]] entries, at most one a tether, each replacing the shared values it names for its tether alone"),
];

/// `[[tether.override]]`: the shared keys one tether may replace, with the shared keys' units
/// and ranges (a test checks that they are the same).
const OVERRIDE: &[Key] = &[
    req("tether", Kind::UInt)
        .range(AtLeast(1.0))
        .means("tether number (1 to tether.count) whose values these are"),
    opt("initial_length_m", Kind::Float)
        .unit("m")
        .range(Positive)
        .default("tether.initial_length_m")
        .means("this tether's unstretched starting length"),
    opt("remote_unit_mass_kg", Kind::Float)
        .unit("kg")
        .range(Positive)
        .default("tether.remote_unit_mass_kg")
        .means("this tether's remote-unit (tip) mass"),
    opt("youngs_modulus_pa", Kind::Float)
        .unit("Pa")
        .range(Positive)
        .default("tether.youngs_modulus_pa")
        .means("this tether's Young's modulus"),
    opt("density_kgpm3", Kind::Float)
        .unit("kg/m^3")
        .range(Positive)
        .default("tether.density_kgpm3")
        .means("this tether's material density"),
    opt("diameter_m", Kind::Float)
        .unit("m")
        .range(Positive)
        .default("tether.diameter_m")
        .means("this tether's wire diameter"),
    opt("speed_mps", Kind::Float)
        .unit("m/s")
        .range(Finite)
        .default("deployment.speed_mps")
        .means("this tether's drum cruise reel speed, negative reeling in (its ramp, target and minimum length are deployment's)"),
];

/// The shared key an override key replaces (`deployment.speed_mps`, else `[tether]`'s).
#[cfg(test)]
fn shared_key(name: &str) -> Option<&'static Key> {
    let section = if name == "speed_mps" {
        DEPLOYMENT
    } else {
        TETHER
    };
    section.iter().find(|k| k.name == name)
}

/// The range of an override key (the shared key's).
pub(crate) fn override_range(name: &str) -> Range {
    OVERRIDE
        .iter()
        .find(|k| k.name == name)
        .map_or(Range::Any, |k| k.range)
}

const DEPLOYMENT: &[Key] = &[
    req("speed_mps", Kind::Float)
        .unit("m/s")
        .range(Finite)
        .means("reel speed: positive reels out, negative reels in (to min_length_m), 0: constant length"),
    req("split", Kind::Bool)
        .means("true: split the drum element past L_max (multiple elements per tether)"),
    req("element_length_m", Kind::Float)
        .unit("m")
        .range(Positive)
        .means("L_s of tether 1; tether j of N <= 4 uses [1 + 0.03 (j - 1) / (N - 1)] L_s (the paper's 1 % a tether for its four), of more [1 + 0.01 ((j - 1) mod 4)] L_s"),
    req("max_element_ratio", Kind::Float)
        .range(Range::Above(1.0))
        .means("L_max = ratio * L_s"),
    opt("split_velocity", Kind::Str)
        .range(Range::OneOf(&["material", "nodal"]))
        .default("material")
        .means("velocity of a node a split inserts: the material velocity, or the plain interpolation of the two node velocities"),
    opt("target_length_m", Kind::Float)
        .unit("m")
        .range(Positive)
        .default("none (no stop)")
        .means("deployed length at which the drums stop, above initial_length_m"),
    opt("ramp_s", Kind::Float)
        .unit("s")
        .range(NonNegative)
        .default("0 (instant)")
        .means("linear ramp of the reel speed up at the start and down before the target (0: instant)"),
    opt("max_elements", Kind::UInt)
        .range(AtLeast(1.0))
        .default("unbounded")
        .means("elements per tether at most, >= tether.initial_elements: a split beyond it first merges the shortest adjacent pair away from the drum"),
    opt("min_length_m", Kind::Float)
        .unit("m")
        .range(Positive)
        .default("none; required when a drum reels in")
        .means("deployed length at which reeling in stops, below initial_length_m"),
    opt("min_element_ratio", Kind::Float)
        .range(Range::Inside(0.0, 1.0))
        .default("0.5")
        .means("L_min = ratio * L_s: a drum element shorter than this merges into its neighbour (reeling in, with split = true); below max_element_ratio - 1, so that neither a split nor a merge calls for the other"),
    opt("schedule", Kind::Tuples(2))
        .range(Finite)
        .default("none (speed_mps and ramp_s)")
        .means("[t_s, speed_mps] rows, times increasing from >= 0: the reel speed of every tether, linear between rows and held before the first and after the last, in place of speed_mps and ramp_s; stops on target_length_m or min_length_m; a jam's release resumes it at the release time"),
    opt("tether_schedule", Kind::Tables(TETHER_SCHEDULE))
        .default("none")
        .means("[[deployment.tether_schedule]] entries: one tether's own schedule, overriding schedule and speed_mps for it"),
];

const TETHER_SCHEDULE: &[Key] = &[
    req("tether", Kind::UInt)
        .range(AtLeast(1.0))
        .means("tether number (1 to tether.count)"),
    req("schedule", Kind::Tuples(2))
        .range(Finite)
        .means("[t_s, speed_mps] rows, as deployment.schedule"),
];

const THRUST: &[Key] = &[
    req("force_n", Kind::Float)
        .unit("N")
        .range(Finite)
        .means("tangential force on each remote unit along the spin direction (the constant law)"),
    opt("law", Kind::Str)
        .range(Range::OneOf(&["constant", "coriolis", "libration"]))
        .default("constant")
        .means("thrust law: force_n; cancel the Coriolis moment of deployment; or Coriolis plus feedback on alpha"),
    opt("k_alpha_n_per_rad", Kind::Float)
        .unit("N/rad")
        .range(Finite)
        .default("0 (no feedback)")
        .means("libration law: feedback gain on the in-plane angle"),
    opt("k_rate_ns_per_rad", Kind::Float)
        .unit("N s/rad")
        .range(Finite)
        .default("0 (no feedback)")
        .means("libration law: feedback gain on the in-plane angle's rate"),
    opt("max_force_n", Kind::Float)
        .unit("N")
        .range(NonNegative)
        .default("none (unlimited)")
        .means("saturation of every law"),
    opt("sample_s", Kind::Float)
        .unit("s")
        .range(Positive)
        .default("1")
        .means("coriolis and libration laws: sample period of the controller, which holds each command until the next sample; every step ends on a sample"),
];

const INTEGRATOR: &[Key] = &[
    req("dt_s", Kind::Float).unit("s").range(Positive).means("time step, at most t_end_s"),
    req("t_end_s", Kind::Float).unit("s").range(Positive).means("end time"),
    req("tolerance", Kind::Float).range(Range::Between(MIN_TOLERANCE, MAX_TOLERANCE)).means("Newton converged when |g| / n <= tolerance (mixed SI units)"),
    req("max_iterations", Kind::UInt).range(AtLeast(1.0)).means("Newton iterations allowed per step before it is halved"),
    opt("max_steps", Kind::Float).range(AtLeast(1.0)).default("1e10").means("most steps a run may take (fixed step: t_end_s / dt_s), refused before it starts: a step far too small is a message, not a run of years"),
    opt("linear_solver", Kind::Str).range(Range::OneOf(&["auto", "structured", "sparse"])).default("\"auto\"").means("LU of the Newton matrix: one general sparse LU, or per-tether blocks and a hub Schur complement; auto: structured from 2048 Newton unknowns (from 256 with adaptive steps; from 512 with fixed steps on unstretched, undamped elements whose slack/taut switches the step does not resolve, which refactorise often), sparse below: every paper case stays on the sparse LU"),
    opt("factor_precision", Kind::Str).range(Range::OneOf(&["auto", "double", "single"])).default("\"auto\"").means("precision in which the structured solver applies its factors (always computed in double): single halves the bytes a solve streams (rounded in place, no extra memory), checked tether by tether at every factorisation (a tether whose test solve is off by more than 1e-3 keeps double factors); auto: single where the factors exceed 8 MiB (large sails, whose solves are bound by memory), double below, so small sails and every paper case solve as before; where tethers share a like tether's factors (at least four alike: their solves stream one tether's factors, not all of them), every factor stays double"),
    opt("step", Kind::Str).range(Range::OneOf(&["fixed", "adaptive"])).default("\"fixed\"").means("fixed: constant dt_s (the paper's method); adaptive: step doubling error control from dt_s"),
    opt("rtol", Kind::Float).range(Positive).default("1e-6").means("adaptive: relative tolerance of the local error (of each kind of state's largest magnitude)"),
    opt("atol", Kind::Float).range(Positive).default("1e-8").means("adaptive: absolute tolerance of the local error (SI units of each state)"),
    opt("dt_min_s", Kind::Float).unit("s").range(Positive).default("1e-9").means("adaptive: smallest step, at most dt_max_s; needing less fails the run"),
    opt("dt_max_s", Kind::Float).unit("s").range(Positive).default("10.0").means("adaptive: largest step"),
    opt("error_norm", Kind::Str).range(Range::OneOf(&["remote_units", "transverse", "full"])).default("\"remote_units\"").means("adaptive: the along-tether motion the error estimate controls: remote_units: the remote units' (their bounce on the tether, which the tensions follow) but not the inner nodes' (the elements' axial vibration); transverse: none; full: all (resolves the axial vibration: small steps)"),
    opt("refresh", Kind::Str).range(Range::OneOf(&super::schema::REFRESH_RULES)).default("\"cost\" (fixed step), \"contraction\" (adaptive)").means("when Newton refactorises its reused Jacobian: cost (once the extra iterations the reused factors have cost, plus those still predicted, would exceed refresh_cost) or contraction (when an iteration leaves more than refresh_contraction of the residual); each default measures as fast or faster than the other rule on the built-in cases of its step, the paper cases included (BENCHMARKS.md); unset with one of the two parameters set: that one's rule (with both: contraction, and a warning names refresh_cost)"),
    opt("refresh_contraction", Kind::Float).range(Range::Inside(0.0, 1.0)).default("0.01").means("refresh = contraction: refactorise when an iteration leaves more than this fraction of the residual (unset: 0.01 fixed, 0.9 adaptive); smaller refactorises more often: a Jacobian reused over thousands of steps goes stale as the sail turns, and 1e-4 saves the second iteration of the matched model at 4-16 elements a tether but makes fast deployments (case G) refactorise every few steps (BENCHMARKS.md)"),
    opt("refresh_cost", Kind::Float).range(AtLeast(1.0)).default("32").means("refresh = cost: the price of one refactorisation in Newton iterations; a Jacobian gone stale for good (a turning sail) is refreshed after about this many extra iterations, one disturbed for a few steps (an element switching between slack and taut) is ridden through (BENCHMARKS.md)"),
    opt("unchecked_corrections", Kind::UInt).range(NonNegative).default("16 (0 where slack/taut switches go unresolved)").means("at most this many Newton solves in a row (an adaptive step makes three) whose predictor already met the tolerance accept their one correction without evaluating the residual after it, while the factors' last measured contraction (of a reused correction, at their own step size) predicts at most half the tolerance; the next such solve is checked; 0: every correction checked (the residual after it is a fifth of a paper case's run; docs/guide/long-runs.md)"),
];

const OUTPUT: &[Key] = &[
    req("interval_s", Kind::Float)
        .unit("s")
        .range(Positive)
        .means("one timeseries.csv row per interval, a multiple of dt_s"),
    opt("checkpoint_interval_s", Kind::Float)
        .unit("s")
        .range(Positive)
        .default("off")
        .means("a checkpoint for resume every interval, a multiple of dt_s"),
    opt("vtk_interval_s", Kind::Float)
        .unit("s")
        .range(Positive)
        .default("off")
        .means("a VTK snapshot (vtk/*.vtp, geometry.pvd) every interval, a multiple of dt_s"),
    opt("vtk_frame", Kind::Str)
        .range(Range::OneOf(&["hub", "encke"]))
        .default("\"hub\"")
        .means("frame of the VTK snapshots: hub body axes, or the non-rotating Encke frame"),
    opt("vtk_binary", Kind::Bool)
        .default("false")
        .means("VTK arrays as raw binary appended data (large meshes) instead of ASCII"),
    opt("geometry_interval_s", Kind::Float)
        .unit("s")
        .range(Positive)
        .default("off")
        .means("every node in geometry.csv every interval, a multiple of dt_s"),
    opt("max_bytes", Kind::Float)
        .unit("bytes")
        .range(Positive)
        .default("1e10")
        .means("most output a run may write (timeseries.csv, geometry.csv, VTK), estimated and refused before it starts: an interval far too small is a message, not a full disk"),
];

const JAM: &[Key] = &[
    req("tether", Kind::UInt)
        .range(AtLeast(1.0))
        .means("tether number (1 to tether.count) whose drum stops"),
    req("time_s", Kind::Float)
        .unit("s")
        .range(Positive)
        .means("when it jams, before t_end_s"),
    opt("thrust_off", Kind::Bool)
        .default("false (the thrust law keeps working)")
        .means("true: the jam also switches the tether's thrust off (the paper's case J), until its release"),
    opt("release_s", Kind::Float)
        .unit("s")
        .range(Positive)
        .default("never")
        .means("when the jam clears, after time_s: the drum runs deployment's speed profile (ramp_s up to speed_mps) again from then, for what is left of target_length_m or min_length_m; a schedule goes on at the release time"),
];

const CUT: &[Key] = &[
    req("tether", Kind::UInt)
        .range(AtLeast(1.0))
        .means("tether number (1 to tether.count) that breaks, at most one [[cut]] a tether"),
    req("time_s", Kind::Float)
        .unit("s")
        .range(Positive)
        .means("when it breaks, before t_end_s"),
    opt("fraction", Kind::Float)
        .range(Range::Inside(0.0, 1.0))
        .default("none (give fraction or p_m)")
        .means("where: this fraction of the deployed (unstretched) length out from the drum; the outer part leaves with the remote unit as one free rigid body, the inner part stays on the drum with a free end"),
    opt("p_m", Kind::Float)
        .unit("m")
        .range(Finite)
        .default("none (give fraction or p_m)")
        .means("or where: the material coordinate of the cut, from 0 at the drum to the tether's initial length at the remote unit (below 0: material paid out after the start), out of the drum at time_s"),
];

/// The top level of a case file, in the order a case is written out.
pub(crate) const ROOT: &[Key] = &[
    req("name", Kind::Str)
        .means("the case's name, in summary.json and the progress lines; letters, digits, _ . - (at most 100). The output directory, unless --out names one: out/<name> for a built-in case or stdin, out/<file stem> for a case file"),
    opt("description", Kind::Str)
        .default("\"\"")
        .means("one line for humans"),
    req("hub", Kind::Table(HUB)).means("the central spacecraft, a homogeneous cylinder"),
    req("orbit", Kind::Table(ORBIT)).means("the heliocentric orbit of the hub's centre of mass"),
    req("spin", Kind::Table(SPIN)).means("the hub's spin and its PD attitude controller"),
    req("tether", Kind::Table(TETHER))
        .means("the tethers, alike except for anchor, initial angles and [[tether.override]]s"),
    req("deployment", Kind::Table(DEPLOYMENT)).means("reeling out and in, and element splitting and merging"),
    opt("thrust", Kind::Table(THRUST))
        .default("zero thrust")
        .means("thrust at the remote units"),
    req("integrator", Kind::Table(INTEGRATOR))
        .means("2-stage Gauss-Legendre and its Newton iteration"),
    req("output", Kind::Table(OUTPUT)).means("what is written, and how often (simulated seconds)"),
    opt("jam", Kind::Tables(JAM))
        .default("none")
        .means("drums that stop: [[jam]] entries"),
    opt("cut", Kind::Tables(CUT))
        .default("none")
        .means("tethers that break: [[cut]] entries"),
    opt("esail", Kind::Table(ESAIL))
        .default("off")
        .means("the solar wind's push on the charged tethers (docs/guide/esail.md)"),
];

const MODULATION: &[Key] = &[
    opt("law", Kind::Str).range(Range::OneOf(&["none", "harmonic", "onoff", "table"])).default("\"none\"").means("harmonic: V_j = V clamp(g0 + amplitude cos(zeta_j - phase_deg), 0, 1), zeta_j tether j's angle in the spin plane from the Sun line's projection (for a Sun-facing sail from the spin axis x the orbit normal, the limit of a small positive sail angle), in the desired attitude; onoff: V_j = V inside arcs_deg of zeta_j, V off outside; table: V_j = V clamp(g_j(t), 0, 1) from file"),
    opt("g0", Kind::Float).range(Range::Between(0.0, 1.0)).default("1").means("harmonic: the mean voltage fraction"),
    opt("amplitude", Kind::Float).range(Range::Between(-1.0, 1.0)).default("0").means("harmonic: the amplitude of the voltage fraction (g0 +- amplitude outside [0, 1] is clamped, with a warning)"),
    opt("phase_deg", Kind::Float).unit("deg").range(Finite).default("0").means("harmonic: the spin phase of the largest voltage"),
    opt("arcs_deg", Kind::Tuples(2)).unit("deg").range(Finite).default("none (always off)").means("onoff: the arcs [from, to] of spin phase zeta_j where the voltage is on, counted in the spin direction from `from` (a jump in the force at each edge: steps do not land on them)"),
    opt("off", Kind::Float).range(Range::Between(0.0, 1.0)).default("0").means("onoff: the voltage fraction outside the arcs"),
    opt("file", Kind::Str).default("none").means("table: a CSV with header t_s,g_1,..,g_N (one column per tether), linear between rows and held outside them, steps ending on its rows; relative to the case file (or the working directory for --set)"),
];

const ESAIL: &[Key] = &[
    opt("enabled", Kind::Bool).default("false").means("the E-sail force on; off, the [esail] table is ignored"),
    opt("model", Kind::Str).range(Range::OneOf(&["janhunen", "trapped", "sigma"])).default("\"janhunen\"").means("force law: janhunen: C = k max(0, V - V_w) sqrt(eps0 m_p n); trapped: with trapped shielding electrons, sigma = 3.09 m_p n u_perp^2 r0 / sqrt(exp[m_p u_perp^2 ln(r0 / r_w) / (e V)] - 1), r0 twice the Debye length (about a fifth of janhunen at 20 kV); sigma: sigma_n_per_m at 1 AU and v_ref_v, scaled by max(0, V - V_w) / (v_ref_v - V_w) and (AU / r)^eta"),
    opt("k", Kind::Float).range(Positive).default("0.18").means("janhunen: the coefficient K (Janhunen's simplified law, no trapped electrons)"),
    opt("sigma_n_per_m", Kind::Float).unit("N/m").range(Positive).default("500e-9").means("sigma: force per length on a tether perpendicular to the wind at 1 AU and v_ref_v"),
    opt("v_ref_v", Kind::Float).unit("V").range(Positive).default("20000").means("sigma: the voltage at which the tether feels sigma_n_per_m, above V_w"),
    opt("eta", Kind::Float).range(Range::Between(0.0, 3.0)).default("1").means("sigma: the force falls as (AU / r)^eta (7/6 for the law with trapped electrons)"),
    opt("electron_temperature_ev", Kind::Float).unit("eV").range(Positive).default("12").means("trapped: the solar wind's electron temperature at 1 AU, T_e = T_e,1AU (AU / r)^(1/3)"),
    opt("wire_radius_m", Kind::Float).unit("m").range(Positive).default("1e-5").means("trapped: the radius r_w of the tether's wires"),
    opt("voltage_v", Kind::FloatOrFloats).unit("V").range(NonNegative).default("20000").means("tether voltage: one for all, or one per tether (positive: the E-sail; a negative polarity is the plasma brake, another law)"),
    opt("on_s", Kind::Float).unit("s").range(NonNegative).default("0").means("the voltages switch on at this time"),
    opt("ramp_s", Kind::Float).unit("s").range(NonNegative).default("0 (instant)").means("the voltages rise smoothly (3 s^2 - 2 s^3) to their value over this time; steps end on its start and end"),
    opt("wind_speed_mps", Kind::Float).unit("m/s").range(Positive).default("400e3").means("solar wind speed u (also sets V_w = m_p u^2 / 2e)"),
    opt("density_1au_m3", Kind::Float).unit("m^-3").range(Positive).default("7.3e6").means("proton density at 1 AU; n = n_1AU (AU / r)^2"),
    opt("modulation", Kind::Table(MODULATION)).default("none (constant voltages)").means("the voltages following each tether's spin phase"),
    opt("wind", Kind::Str).range(Range::OneOf(&["sunline", "aberrated", "relative"])).default("\"sunline\"").means("sunline: the wind along the Sun line through each element's midpoint; aberrated: minus the orbital velocity as well (about 4.3 deg off the Sun line at 1 AU); relative: minus the tether's own velocity too, so that the spin drags on the wind"),
    opt("wind_file", Kind::Str).default("none (the nominal wind; \"\" too)").means("an observed wind at the sail: a CSV with header t_s,u_mps,n_m3, linear between rows and held outside them, steps ending on its rows; it replaces wind_speed_mps and the density n_1AU (AU / r)^2 (V_w keeps wind_speed_mps); relative to the case file (or the working directory for --set)"),
];

/// The key naming a section by its dotted path (`"tether"`, `"jam"`, `"tether.override"`).
fn section_key(section: &str) -> Option<&'static Key> {
    let mut keys = ROOT;
    let mut found = None;
    for part in section.split('.') {
        let key = keys.iter().find(|k| k.name == part)?;
        keys = match key.kind {
            Kind::Table(sub) | Kind::Tables(sub) => sub,
            _ => return None,
        };
        found = Some(key);
    }
    found
}

/// The keys of a section by its dotted path (`""` for the top level, `"jam"` for a `[[jam]]`
/// entry, `"tether.override"` for a `[[tether.override]]` one).
pub(crate) fn section_keys(section: &str) -> Option<&'static [Key]> {
    if section.is_empty() {
        return Some(ROOT);
    }
    section_key(section).and_then(|k| match k.kind {
        Kind::Table(sub) | Kind::Tables(sub) => Some(sub),
        _ => None,
    })
}

/// Where a key of a section is, for messages: "at the top level", "in \[tether\]", "in \[\[jam\]\]".
pub(crate) fn section_label(section: &str) -> String {
    let is_array = section_key(section).is_some_and(|k| matches!(k.kind, Kind::Tables(_)));
    if section.is_empty() {
        "at the top level".to_string()
    } else if is_array {
        format!("in [[{section}]]")
    } else {
        format!("in [{section}]")
    }
}

/// The keys allowed in a section, comma-separated, for messages.
pub(crate) fn allowed_keys(section: &str) -> String {
    section_keys(section)
        .map(|keys| keys.iter().map(|k| k.name).collect::<Vec<_>>().join(", "))
        .unwrap_or_default()
}

/// Words for what a kind of key takes.
pub(crate) fn describe(kind: Kind) -> String {
    match kind {
        Kind::Float => "a number".into(),
        Kind::UInt => "a non-negative integer".into(),
        Kind::Bool => "true or false".into(),
        Kind::Str => "a string".into(),
        Kind::Floats(Some(n)) => format!("an array of {n} numbers"),
        Kind::Floats(None) => "an array of numbers".into(),
        Kind::FloatOrFloats => "a number or an array of numbers".into(),
        Kind::Tuples(3) => "an array of [x, y, z] points".into(),
        Kind::Tuples(n) => format!("an array of arrays of {n} numbers"),
        Kind::Table(_) => "a table".into(),
        Kind::Tables(_) => "an array of tables".into(),
    }
}

/// Every dotted path a `--set` may name: the sections, their keys, and the top-level keys.
pub(crate) fn settable_paths() -> Vec<String> {
    let mut paths = Vec::new();
    for key in ROOT {
        paths.push(key.name.to_string());
        if let Kind::Table(sub) = key.kind {
            paths.extend(sub.iter().map(|k| format!("{}.{}", key.name, k.name)));
        }
    }
    paths
}

/// Checks a parsed case tree against the key schema: unknown keys anywhere first (they are the
/// likelier cause of any missing key), then missing keys and types.
pub(crate) fn check_tree(root: &Table) -> Result<(), CaseError> {
    unknown_keys(root, ROOT, "")?;
    check_table(root, ROOT, "")
}

fn unknown_keys(table: &Table, keys: &'static [Key], section: &str) -> Result<(), CaseError> {
    for (name, value) in table {
        let Some(key) = keys.iter().find(|k| k.name == name) else {
            return Err(CaseError::UnknownKey {
                key: name.clone(),
                section: section.to_string(),
                suggestion: suggest(name, keys.iter().map(|k| k.name)),
            });
        };
        match (key.kind, value) {
            (Kind::Table(sub), Value::Table(inner)) => {
                unknown_keys(inner, sub, &join(section, key.name))?
            }
            (Kind::Tables(sub), Value::Array(items)) => {
                let path = join(section, key.name);
                for (i, item) in items.iter().enumerate() {
                    if let Value::Table(inner) = item {
                        unknown_keys(inner, sub, &path)
                            .map_err(|e| per_tether(e, &path, i, inner))?;
                    }
                }
            }
            _ => {}
        }
    }
    Ok(())
}

/// An unknown key in an entry of an array of tables inside a section (`[[tether.override]]`),
/// whose entries are each one tether's: the error names the entry and its tether as well.
fn per_tether(e: CaseError, path: &str, i: usize, entry: &Table) -> CaseError {
    let (CaseError::UnknownKey { key, .. }, true, Some(Value::Integer(n))) =
        (&e, path.contains('.'), entry.get("tether"))
    else {
        return e;
    };
    CaseError::Invalid {
        field: format!("{path}[{i}].{key}"),
        message: format!("tether {n}: {e}"),
    }
}

fn join(prefix: &str, name: &str) -> String {
    if prefix.is_empty() {
        name.to_string()
    } else {
        format!("{prefix}.{name}")
    }
}

fn check_table(table: &Table, keys: &'static [Key], prefix: &str) -> Result<(), CaseError> {
    for key in keys {
        let field = join(prefix, key.name);
        match table.get(key.name) {
            // A negative count: say what range it has, not just "non-negative".
            Some(Value::Integer(i)) if matches!(key.kind, Kind::UInt) && *i < 0 => {
                let message = match key.range {
                    Range::Any => format!("must be a non-negative integer, found {i}"),
                    range => format!("must be an integer {}, found {i}", range.describe()),
                };
                return Err(CaseError::Invalid { field, message });
            }
            Some(value) => check_value(value, key.kind, &field)?,
            None if key.required => {
                let message = match key.kind {
                    Kind::Table(_) => format!("missing; the case needs a [{field}] table"),
                    kind => format!("missing; this key is required ({})", describe(kind)),
                };
                return Err(CaseError::Invalid { field, message });
            }
            None => {}
        }
    }
    Ok(())
}

fn check_value(value: &Value, kind: Kind, field: &str) -> Result<(), CaseError> {
    let wrong = || CaseError::Invalid {
        field: field.to_string(),
        message: format!(
            "expected {}, found {} {}",
            describe(kind),
            value.type_str(),
            short(value)
        ),
    };
    match (kind, value) {
        (Kind::Float, Value::Float(_) | Value::Integer(_)) => Ok(()),
        (Kind::UInt, Value::Integer(i)) if *i >= 0 => Ok(()),
        (Kind::Bool, Value::Boolean(_)) | (Kind::Str, Value::String(_)) => Ok(()),
        (Kind::Floats(len), Value::Array(items)) => {
            if let Some(n) = len
                && items.len() != n
            {
                return Err(CaseError::Invalid {
                    field: field.to_string(),
                    message: format!(
                        "expected an array of {n} numbers, found {} element(s)",
                        items.len()
                    ),
                });
            }
            for (i, item) in items.iter().enumerate() {
                check_value(item, Kind::Float, &format!("{field}[{i}]"))?;
            }
            Ok(())
        }
        (Kind::FloatOrFloats, Value::Float(_) | Value::Integer(_)) => Ok(()),
        (Kind::FloatOrFloats, Value::Array(_)) => check_value(value, Kind::Floats(None), field),
        (Kind::Tuples(n), Value::Array(items)) => {
            for (i, item) in items.iter().enumerate() {
                check_value(item, Kind::Floats(Some(n)), &format!("{field}[{i}]"))?;
            }
            Ok(())
        }
        (Kind::Table(sub), Value::Table(inner)) => check_table(inner, sub, field),
        (Kind::Tables(sub), Value::Array(items)) => {
            for (i, item) in items.iter().enumerate() {
                let entry = format!("{field}[{i}]");
                match item {
                    Value::Table(inner) => check_table(inner, sub, &entry)?,
                    other => {
                        return Err(CaseError::Invalid {
                            field: entry,
                            message: format!(
                                "expected a table, found {} {}",
                                other.type_str(),
                                short(other)
                            ),
                        });
                    }
                }
            }
            Ok(())
        }
        _ => Err(wrong()),
    }
}

/// Checks every value of a case tree against its key's [`Range`] (called by
/// [`super::validate`]).
pub(crate) fn check_ranges(root: &Table) -> Result<(), CaseError> {
    ranges_in(root, ROOT, "")
}

fn ranges_in(table: &Table, keys: &'static [Key], prefix: &str) -> Result<(), CaseError> {
    for key in keys {
        let Some(value) = table.get(key.name) else {
            continue;
        };
        let field = join(prefix, key.name);
        match (key.kind, value) {
            (Kind::Table(sub), Value::Table(inner)) => ranges_in(inner, sub, &field)?,
            (Kind::Tables(sub), Value::Array(items)) => {
                for (i, item) in items.iter().enumerate() {
                    if let Value::Table(inner) = item {
                        ranges_in(inner, sub, &format!("{field}[{i}]"))?;
                    }
                }
            }
            _ => range_of(value, key.range, &field)?,
        }
    }
    Ok(())
}

fn range_of(value: &Value, range: Range, field: &str) -> Result<(), CaseError> {
    let bad = |message| CaseError::Invalid {
        field: field.to_string(),
        message,
    };
    match value {
        Value::Float(x) => range.check(*x).map_err(bad),
        Value::Integer(i) => range.check(*i as f64).map_err(bad),
        Value::String(s) => range.check_str(s).map_err(bad),
        Value::Array(items) => {
            for (i, item) in items.iter().enumerate() {
                range_of(item, range, &format!("{field}[{i}]"))?;
            }
            Ok(())
        }
        _ => Ok(()),
    }
}

/// A number for a message: `1e-30`, not thirty zeros.
pub(crate) fn number(x: f64) -> String {
    if x != 0.0 && x.is_finite() && !(1e-4..1e15).contains(&x.abs()) {
        format!("{x:e}")
    } else {
        format!("{x}")
    }
}

/// Every key as `(dotted path, key)`, sections included, in schema order (for `esail keys`).
pub(crate) fn all_keys() -> Vec<(String, &'static Key)> {
    fn walk(prefix: &str, keys: &'static [Key], out: &mut Vec<(String, &'static Key)>) {
        for key in keys {
            let path = join(prefix, key.name);
            out.push((path.clone(), key));
            if let Kind::Table(sub) | Kind::Tables(sub) = key.kind {
                walk(&path, sub, out);
            }
        }
    }
    let mut out = Vec::new();
    walk("", ROOT, &mut out);
    out
}

/// A value for a message, cut to a readable length.
fn short(value: &Value) -> String {
    let text = super::literal::inline(value);
    if text.chars().count() > 40 {
        format!("{}...", text.chars().take(37).collect::<String>())
    } else {
        text
    }
}

/// The candidate closest to `word`: one that is `word` plus a suffix (`mass` -> `mass_kg`), else
/// the nearest by edit distance if that is at most a third of the word (at least 2).
pub(crate) fn suggest<'a>(word: &str, candidates: impl Iterator<Item = &'a str>) -> Option<String> {
    let lower = word.to_ascii_lowercase();
    let candidates: Vec<&str> = candidates.collect();
    if let Some(c) = candidates
        .iter()
        .filter(|c| !lower.is_empty() && c.starts_with(&lower))
        .min_by_key(|c| c.len())
    {
        return Some(c.to_string());
    }
    let limit = (word.chars().count() / 3).max(2);
    candidates
        .iter()
        .map(|c| (levenshtein(&lower, c), *c))
        .filter(|(d, _)| *d <= limit)
        .min_by_key(|(d, _)| *d)
        .map(|(_, c)| c.to_string())
}

/// Edit distance (insertions, deletions, substitutions) between two strings, by characters.
pub(crate) fn levenshtein(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut diagonal = row[0];
        row[0] = i + 1;
        for (j, cb) in b.iter().enumerate() {
            let substitute = diagonal + usize::from(ca != *cb);
            diagonal = row[j + 1];
            row[j + 1] = substitute.min(row[j] + 1).min(diagonal + 1);
        }
    }
    row[b.len()]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn levenshtein_basics() {
        assert_eq!(levenshtein("", ""), 0);
        assert_eq!(levenshtein("abc", ""), 3);
        assert_eq!(levenshtein("", "abc"), 3);
        assert_eq!(levenshtein("kitten", "sitting"), 3);
        assert_eq!(levenshtein("densty_kgpm3", "density_kgpm3"), 1);
        assert_eq!(levenshtein("flaw", "lawn"), 2);
    }

    #[test]
    fn suggestions() {
        let keys = || TETHER.iter().map(|k| k.name);
        assert_eq!(
            suggest("densty_kgpm3", keys()).as_deref(),
            Some("density_kgpm3")
        );
        assert_eq!(suggest("diameter", keys()).as_deref(), Some("diameter_m"));
        assert_eq!(suggest("COUNT", keys()).as_deref(), Some("count"));
        assert_eq!(suggest("zzzzzzzzzz", keys()), None);
    }
}

#[cfg(test)]
mod metadata {
    use super::*;

    #[test]
    fn every_key_says_what_it_means_and_numbers_have_a_range() {
        for (path, key) in all_keys() {
            assert!(!key.meaning.is_empty(), "{path}: no meaning");
            assert!(
                key.required || !key.default.is_empty(),
                "{path}: no default"
            );
            let numeric = matches!(
                key.kind,
                Kind::Float | Kind::UInt | Kind::Floats(_) | Kind::FloatOrFloats | Kind::Tuples(_)
            );
            assert!(
                !numeric || !matches!(key.range, Range::Any),
                "{path}: no range"
            );
        }
    }

    /// An override key takes what the shared key it replaces takes.
    #[test]
    fn override_keys_have_the_shared_keys_units_and_ranges() {
        for key in &OVERRIDE[1..] {
            let shared =
                shared_key(key.name).unwrap_or_else(|| panic!("{}: no shared key", key.name));
            assert_eq!(key.unit, shared.unit, "{}", key.name);
            assert_eq!(
                format!("{:?}", key.range),
                format!("{:?}", shared.range),
                "{}",
                key.name
            );
            assert!(!shared.required || !key.required, "{}", key.name);
        }
        let names: Vec<&str> = crate::case::TetherOverride::default()
            .values()
            .iter()
            .map(|(n, _)| *n)
            .collect();
        let keys: Vec<&str> = OVERRIDE[1..].iter().map(|k| k.name).collect();
        assert_eq!(names, keys);
    }

    /// The defaults printed by `esail keys` are what serde supplies when the key is absent.
    #[test]
    fn printed_defaults_are_the_defaults_serde_supplies() {
        let full = super::super::tree(&super::super::builtin("A").unwrap()).unwrap();
        let mut checked = 0;
        for (path, key) in all_keys() {
            let Ok(expected) = format!("v = {}", key.default).parse::<Table>() else {
                continue; // "off", "none", "0 for every tether": described, not literal
            };
            // These stay absent (vtk_binary: written only when true), which the code reads as the
            // default printed (thrust.sample_s: only the laws that read the state have one).
            // [esail] is absent from case A; its defaults: the next test.
            if key.required
                || path.starts_with("esail.")
                || [
                    "output.vtk_frame",
                    "output.vtk_binary",
                    "integrator.linear_solver",
                    "integrator.factor_precision",
                    "integrator.refresh",
                    "integrator.refresh_contraction",
                    "integrator.refresh_cost",
                    "integrator.unchecked_corrections",
                    "integrator.max_steps",
                    "output.max_bytes",
                    "integrator.error_norm",
                    "thrust.sample_s",
                    "deployment.min_element_ratio",
                    "spin.sail_angle_deg",
                    "spin.hold",
                    "orbit.eccentricity",
                    "orbit.true_anomaly_deg",
                    "orbit.rectify_m",
                ]
                .contains(&path.as_str())
            {
                continue;
            }
            let mut tree = full.clone();
            let (section, name) = path.rsplit_once('.').unwrap_or(("", path.as_str()));
            let table = if section.is_empty() {
                &mut tree
            } else {
                tree.get_mut(section).and_then(Value::as_table_mut).unwrap()
            };
            table.remove(name);
            let case = super::super::from_tree(tree).unwrap();
            let back = super::super::tree(&case).unwrap();
            let value = if section.is_empty() {
                back.get(name)
            } else {
                back[section].get(name)
            };
            assert_eq!(value, expected.get("v"), "{path}");
            checked += 1;
        }
        assert!(checked >= 5, "only {checked} defaults checked");
    }

    /// The `[esail]` defaults printed by `esail keys` are the force law's when the keys are
    /// absent.
    #[test]
    fn printed_e_sail_defaults_are_the_force_law_s() {
        use crate::force::esail::Law;
        let printed = |name: &str| -> f64 {
            let key = ESAIL.iter().find(|k| k.name == name).unwrap();
            key.default.parse().unwrap()
        };
        let on = super::super::Esail {
            enabled: true,
            ..Default::default()
        };
        let wind = on.solar_wind(4).unwrap().unwrap();
        assert_eq!(wind.law, Law::Janhunen { k: printed("k") });
        assert_eq!(wind.voltage, vec![printed("voltage_v"); 4]);
        assert_eq!(wind.speed, printed("wind_speed_mps"));
        assert_eq!(wind.density_1au, printed("density_1au_m3"));
        assert_eq!(wind.on_s, printed("on_s"));
        let sigma = super::super::Esail {
            model: Some("sigma".into()),
            ..on.clone()
        };
        let Law::Sigma { sigma, v_ref, eta } = sigma.solar_wind(4).unwrap().unwrap().law else {
            panic!("the sigma law");
        };
        assert_eq!(
            (sigma, v_ref, eta),
            (printed("sigma_n_per_m"), printed("v_ref_v"), printed("eta"))
        );
        let trapped = super::super::Esail {
            model: Some("trapped".into()),
            ..on
        };
        let Law::Trapped {
            electron_temperature_ev,
            wire_radius,
        } = trapped.solar_wind(4).unwrap().unwrap().law
        else {
            panic!("the trapped law");
        };
        assert_eq!(
            (electron_temperature_ev, wire_radius),
            (printed("electron_temperature_ev"), printed("wire_radius_m"))
        );
    }
}
