//! The case file: every key a user can write, with SI units in the name.
//!
//! `deny_unknown_fields` everywhere: a misspelt key is an error, never silently ignored.

use super::CaseError;
use serde::{Deserialize, Serialize};

/// One simulation case: a whole case file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Case {
    /// The case's name: letters, digits, `_`, `.`, `-` only (where it names the output
    /// directory: the `name` key's meaning in `keys.rs`).
    pub name: String,
    /// One line for humans.
    #[serde(default)]
    pub description: String,
    /// `[hub]`.
    pub hub: Hub,
    /// `[orbit]`.
    pub orbit: Orbit,
    /// `[spin]`.
    pub spin: Spin,
    /// `[tether]`.
    pub tether: Tether,
    /// `[deployment]`.
    pub deployment: Deployment,
    /// `[thrust]`; zero thrust if absent.
    #[serde(default)]
    pub thrust: Thrust,
    /// `[integrator]`.
    pub integrator: Integrator,
    /// `[output]`.
    pub output: Output,
    /// `[[jam]]` entries; none by default.
    #[serde(default, rename = "jam", skip_serializing_if = "Vec::is_empty")]
    pub jams: Vec<Jam>,
    /// `[[cut]]` entries (tethers that break); none by default.
    #[serde(default, rename = "cut", skip_serializing_if = "Vec::is_empty")]
    pub cuts: Vec<Cut>,
    /// `[esail]`: the solar wind's push on the charged tethers; off if absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub esail: Option<Esail>,
}

impl Case {
    /// Whether the E-sail force is on (an `[esail]` table with `enabled = true`).
    pub fn esail_enabled(&self) -> bool {
        self.esail.as_ref().is_some_and(|e| e.enabled)
    }
}

/// The E-sail force (ESAIL.md; [`crate::force::esail`]).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Esail {
    /// Off: the table is ignored.
    #[serde(default)]
    pub enabled: bool,
    /// `"janhunen"` (the default), `"trapped"` or `"sigma"`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model: Option<String>,
    /// Janhunen's coefficient `K` (0.18).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub k: Option<f64>,
    /// `"sigma"`: force per length (N/m) at 1 AU and `v_ref_v`, perpendicular to the wind.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sigma_n_per_m: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub v_ref_v: Option<f64>,
    /// `"sigma"`: the exponent of `(AU / r)` (1).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub eta: Option<f64>,
    /// `"trapped"`: the electron temperature at 1 AU (eV, 12) and the wire radius (m, 1e-5).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub electron_temperature_ev: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub wire_radius_m: Option<f64>,
    /// Volts: one for all tethers, or one per tether (20 kV).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub voltage_v: Option<Voltage>,
    /// Switch-on time and smooth ramp (s).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub on_s: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ramp_s: Option<f64>,
    /// Wind speed (m/s, 400e3) and proton density at 1 AU (m^-3, 7.3e6).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub wind_speed_mps: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub density_1au_m3: Option<f64>,
    /// `"sunline"` (the default) or `"aberrated"`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub wind: Option<String>,
    /// A CSV `t_s,u_mps,n_m3` of an observed wind at the sail, in place of the nominal one
    /// (none if absent or empty).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub wind_file: Option<String>,
    /// `[esail.modulation]`: the voltages following the spin phase; constant if absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub modulation: Option<Modulation>,
}

/// Voltage modulation (`[esail.modulation]`).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Modulation {
    /// `"none"` (the default), `"harmonic"` (`g = g0 + amplitude cos(zeta_j - phase)`),
    /// `"onoff"` (on inside `arcs_deg`, `off` elsewhere) or `"table"` (`file`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub law: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub g0: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub amplitude: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub phase_deg: Option<f64>,
    /// `"onoff"`: the arcs `[from, to]` of spin phase (deg) where the voltage is on.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub arcs_deg: Option<Vec<[f64; 2]>>,
    /// `"onoff"`: the voltage fraction outside the arcs (0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub off: Option<f64>,
    /// `"table"`: a CSV `t_s,g_1,..,g_N`, one column per tether.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub file: Option<String>,
}

impl Modulation {
    /// The header a `"table"` file must have for `count` tethers.
    pub fn table_columns(count: usize) -> Vec<String> {
        std::iter::once("t_s".to_string())
            .chain((1..=count).map(|j| format!("g_{j}")))
            .collect()
    }

    /// The law of this table for `count` tethers (a table file read); none for `"none"`.
    pub fn law(&self, count: usize) -> Result<Option<crate::force::esail::Modulation>, CaseError> {
        use crate::force::esail::Modulation as Law;
        Ok(match self.law.as_deref().unwrap_or("none") {
            "harmonic" => Some(Law::Harmonic {
                g0: self.g0.unwrap_or(1.0),
                amplitude: self.amplitude.unwrap_or(0.0),
                phase: self.phase_deg.unwrap_or(0.0).to_radians(),
            }),
            "onoff" => Some(Law::OnOff {
                arcs: self
                    .arcs_deg
                    .iter()
                    .flatten()
                    .map(|[a, b]| (a.to_radians(), b.to_radians()))
                    .collect(),
                off: self.off.unwrap_or(0.0),
            }),
            "table" => {
                let Some(path) = self.file.as_deref().filter(|p| !p.is_empty()) else {
                    return Err(CaseError::Invalid {
                        field: "esail.modulation.file".into(),
                        message: "law = \"table\" needs a file (a CSV t_s,g_1,..,g_N)".into(),
                    });
                };
                let columns = Self::table_columns(count);
                Some(Law::Table(super::table::read(
                    path,
                    "esail.modulation.file",
                    &columns,
                )?))
            }
            _ => None,
        })
    }
}

/// One voltage for every tether, or one per tether.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum Voltage {
    All(f64),
    PerTether(Vec<f64>),
}

impl Esail {
    pub const VOLTAGE_V: f64 = 20e3;

    /// The voltage of each of `count` tethers (a wrong-length array is refused by
    /// validation).
    pub fn voltages(&self, count: usize) -> Vec<f64> {
        match &self.voltage_v {
            None => vec![Self::VOLTAGE_V; count],
            Some(Voltage::All(v)) => vec![*v; count],
            Some(Voltage::PerTether(v)) => v.clone(),
        }
    }

    /// The force law and wind of this table, for `count` tethers, its files read; none when
    /// off.
    pub fn solar_wind(
        &self,
        count: usize,
    ) -> Result<Option<crate::force::esail::SolarWind>, CaseError> {
        use crate::force::esail::{Frame, JANHUNEN_K, Law, SolarWind};
        if !self.enabled {
            return Ok(None);
        }
        let law = match self.model.as_deref().unwrap_or("janhunen") {
            "sigma" => Law::Sigma {
                sigma: self.sigma_n_per_m.unwrap_or(500e-9),
                v_ref: self.v_ref_v.unwrap_or(Self::VOLTAGE_V),
                eta: self.eta.unwrap_or(1.0),
            },
            "trapped" => Law::Trapped {
                electron_temperature_ev: self.electron_temperature_ev.unwrap_or(12.0),
                wire_radius: self.wire_radius_m.unwrap_or(1e-5),
            },
            _ => Law::Janhunen {
                k: self.k.unwrap_or(JANHUNEN_K),
            },
        };
        let history = match self.wind_file.as_deref().filter(|p| !p.is_empty()) {
            Some(path) => {
                let columns = ["t_s", "u_mps", "n_m3"].map(String::from);
                let h = super::table::read(path, "esail.wind_file", &columns)?;
                for (k, name) in [(0, "u_mps"), (1, "n_m3")] {
                    if let Some(i) = h.columns[k].iter().position(|&x| x <= 0.0) {
                        return Err(CaseError::Invalid {
                            field: "esail.wind_file".into(),
                            message: format!(
                                "{path}: {name} must be > 0, found {} at t_s = {}",
                                h.columns[k][i], h.t[i]
                            ),
                        });
                    }
                }
                Some(h)
            }
            None => None,
        };
        Ok(Some(SolarWind {
            law,
            frame: self
                .wind
                .as_deref()
                .and_then(Frame::parse)
                .unwrap_or(Frame::Sunline),
            speed: self.wind_speed_mps.unwrap_or(400e3),
            density_1au: self.density_1au_m3.unwrap_or(7.3e6),
            voltage: self.voltages(count),
            on_s: self.on_s.unwrap_or(0.0),
            ramp_s: self.ramp_s.unwrap_or(0.0),
            modulation: match &self.modulation {
                Some(m) => m.law(count)?,
                None => None,
            },
            history,
        }))
    }

    /// The case's relative file paths made absolute against `base` (a case file's folder,
    /// or the working directory), so that a run directory's copy of the case, and a resume
    /// from elsewhere, still find them.
    pub fn anchor_paths(&mut self, base: &std::path::Path) {
        let files = [
            self.wind_file.as_mut(),
            self.modulation.as_mut().and_then(|m| m.file.as_mut()),
        ];
        for path in files.into_iter().flatten() {
            if std::path::Path::new(path.as_str()).is_relative() {
                let joined = base.join(path.as_str());
                *path = std::path::absolute(&joined)
                    .unwrap_or(joined)
                    .display()
                    .to_string();
            }
        }
    }
}

/// The central spacecraft, a homogeneous cylinder about body z.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Hub {
    /// Hub mass (kg).
    pub mass_kg: f64,
    /// Cylinder radius (m).
    pub radius_m: f64,
    /// Cylinder height along body z (m).
    pub height_m: f64,
}

/// The heliocentric orbit of the hub's centre of mass: circular by default.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Orbit {
    /// Orbit radius, the semi-major axis of an elliptic one (AU, 1 AU = 1.495978707e11 m).
    pub radius_au: f64,
    /// Sun's gravitational parameter (m^3/s^2).
    pub mu_sun_m3ps2: f64,
    /// `false`: no solar gravity at all (for checks).
    #[serde(default = "yes")]
    pub gravity: bool,
    /// Eccentricity, in `[0, 1)`; 0 (absent): circular, the paper's orbit.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub eccentricity: Option<f64>,
    /// True anomaly at `t = 0` (deg): the hub starts on `+X_g`, the perihelion this far
    /// behind it. 0 (absent): at perihelion.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub true_anomaly_deg: Option<f64>,
    /// Re-base the Encke reference on the osculating orbit of the centre of mass when that
    /// is this far from it (m); absent: [`crate::force::gravity::DEFAULT_RECTIFY_M`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rectify_m: Option<f64>,
}

impl Orbit {
    /// The rectification threshold (m).
    pub fn rectify_m(&self) -> f64 {
        self.rectify_m
            .unwrap_or(crate::force::gravity::DEFAULT_RECTIFY_M)
    }
}

/// The hub's spin and its PD attitude controller.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Spin {
    /// Initial and desired body rate (deg/s, body axes).
    pub rate_degps: [f64; 3],
    /// Proportional gain (diagonal), >= 0.
    pub kp: f64,
    /// Derivative gain (diagonal), >= 0.
    pub kd: f64,
    /// `false`: control torque identically zero (closed system, for conservation checks).
    /// `kp = kd = 0` also switches the controller off (`M_c = 0`, feed-forward included), as
    /// the case-file contract says; any other gains keep the full computed-torque law.
    #[serde(default = "yes")]
    pub control: bool,
    /// The sail angle (deg, -89 to 89): the spin axis turned from the Sun line about the
    /// orbit normal, towards the orbital motion when positive (a prograde transverse thrust);
    /// held in inertial axes by the controller. 0 (absent): Sun-facing, the paper's sail.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sail_angle_deg: Option<f64>,
    /// `"inertial"` (absent): the desired attitude turns at `rate_degps` alone; `"sunline"`:
    /// it also turns about the orbit normal at the orbit's rate, so that the sail angle is
    /// held against the turning Sun line.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub hold: Option<String>,
}

/// The tethers: all alike except for their anchor, initial angles and overrides.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Tether {
    /// Number of tethers, >= 1.
    pub count: usize,
    /// Anchor of each tether on the hub, body frame (m), one per tether, off the spin axis.
    pub anchors_m: Vec<[f64; 3]>,
    /// Tether material density (kg/m^3).
    pub density_kgpm3: f64,
    /// Tether wire diameter (m).
    pub diameter_m: f64,
    /// Young's modulus (Pa).
    pub youngs_modulus_pa: f64,
    /// Unstretched length each tether starts with (m).
    pub initial_length_m: f64,
    /// Mass at each tether's tip (kg).
    pub remote_unit_mass_kg: f64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    /// Initial in-plane angle of each tether from radial, in (-90, 90) deg; 0 if absent.
    pub initial_alpha_deg: Option<Vec<f64>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    /// Initial out-of-plane angle of each tether, in (-90, 90) deg; 0 if absent.
    pub initial_beta_deg: Option<Vec<f64>>,
    /// Equal elements each tether starts with (constant-length studies). Default 1.
    #[serde(default = "one")]
    pub initial_elements: usize,
    /// Start pre-stretched to the relative equilibrium of the spinning sail. Default true.
    #[serde(default = "yes")]
    pub prestretch: bool,
    /// Kelvin-Voigt axial damping while taut, `T = max(0, EA eps + c r deps/dt)` with `r =
    /// min(1, eps / 1e-7)` (the damping engages over the first 1e-7 of strain): `c` (N s) when
    /// at least 0, minus a fraction of each element's critical axial damping when negative:
    /// `c = zeta ell sqrt(EA mu)` for `-zeta`, MoorDyn's `BA/-zeta`. Default 0, the paper's
    /// undamped tether.
    #[serde(default)]
    pub axial_damping: f64,
    /// `[[tether.override]]`: tethers whose own values differ from the shared ones; none by
    /// default.
    #[serde(default, rename = "override", skip_serializing_if = "Vec::is_empty")]
    pub overrides: Vec<TetherOverride>,
}

/// One tether's own values (`[[tether.override]]`): each key given replaces the shared
/// `[tether]` (or `[deployment]`) value for that tether alone.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TetherOverride {
    /// Tether number, from 1.
    pub tether: usize,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub initial_length_m: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub remote_unit_mass_kg: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub youngs_modulus_pa: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub density_kgpm3: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub diameter_m: Option<f64>,
    /// The drum's cruise reel-out speed (m/s), in place of `deployment.speed_mps`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub speed_mps: Option<f64>,
}

impl TetherOverride {
    /// Every overridable key with its value here (`None`: the shared value), in key order.
    pub fn values(&self) -> [(&'static str, Option<f64>); 6] {
        [
            ("initial_length_m", self.initial_length_m),
            ("remote_unit_mass_kg", self.remote_unit_mass_kg),
            ("youngs_modulus_pa", self.youngs_modulus_pa),
            ("density_kgpm3", self.density_kgpm3),
            ("diameter_m", self.diameter_m),
            ("speed_mps", self.speed_mps),
        ]
    }
}

/// The values one tether is built with: the shared keys with its override applied.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TetherValues {
    pub initial_length_m: f64,
    pub remote_unit_mass_kg: f64,
    pub youngs_modulus_pa: f64,
    pub density_kgpm3: f64,
    pub diameter_m: f64,
    /// Cruise reel-out speed (m/s).
    pub speed_mps: f64,
}

impl Case {
    /// Tether `j`'s own values (`j` from 0): the shared `[tether]` and `deployment.speed_mps`,
    /// replaced key by key by its `[[tether.override]]` (validation allows one per tether).
    pub fn tether_values(&self, j: usize) -> TetherValues {
        let t = &self.tether;
        let o = t.overrides.iter().find(|o| o.tether == j + 1);
        let pick =
            |f: fn(&TetherOverride) -> Option<f64>, shared: f64| o.and_then(f).unwrap_or(shared);
        TetherValues {
            initial_length_m: pick(|o| o.initial_length_m, t.initial_length_m),
            remote_unit_mass_kg: pick(|o| o.remote_unit_mass_kg, t.remote_unit_mass_kg),
            youngs_modulus_pa: pick(|o| o.youngs_modulus_pa, t.youngs_modulus_pa),
            density_kgpm3: pick(|o| o.density_kgpm3, t.density_kgpm3),
            diameter_m: pick(|o| o.diameter_m, t.diameter_m),
            speed_mps: pick(|o| o.speed_mps, self.deployment.speed_mps),
        }
    }

    /// Whether tether `j`'s drum (`j` from 0) ever reels in: its schedule has a negative
    /// speed, or its own speed is negative.
    pub fn reels_in(&self, j: usize) -> bool {
        match self.reel(j).profile {
            crate::tether::drum::Profile::Schedule(rows) => rows.iter().any(|r| r[1] < 0.0),
            crate::tether::drum::Profile::Trapezoid { speed, .. } => speed < 0.0,
        }
    }

    /// Tether `j`'s reel (`j` from 0): its schedule, or the trapezoid of its own speed and
    /// `ramp_s`, bounded by the target (reeling out) and the minimum length (reeling in) less
    /// its own initial length.
    pub fn reel(&self, j: usize) -> crate::tether::Reel {
        use crate::tether::drum::Profile;
        let (dep, v) = (&self.deployment, self.tether_values(j));
        let profile = match dep.schedule_of(j) {
            Some(rows) => Profile::Schedule(rows.to_vec()),
            None => Profile::Trapezoid {
                speed: v.speed_mps,
                ramp: dep.ramp_s.unwrap_or(0.0),
            },
        };
        crate::tether::Reel {
            profile,
            upper: dep.target_length_m.map(|l| l - v.initial_length_m),
            lower: dep.min_length_m.map(|l| l - v.initial_length_m),
        }
    }
}

/// Reeling out and in, and element splitting and merging.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Deployment {
    /// Reel speed (m/s): positive reels out, negative reels in, 0: constant length.
    pub speed_mps: f64,
    /// `true`: "multiple elements per tether" (split the drum element past `L_max`).
    pub split: bool,
    /// `L_s` of tether 1; tether `j` of `N <= 4` uses `[1 + 0.03 (j - 1) / (N - 1)] L_s` (the
    /// paper's 1 % a tether for its four), of more `[1 + 0.01 ((j - 1) mod 4)] L_s`.
    pub element_length_m: f64,
    /// `L_max = ratio * L_s`.
    pub max_element_ratio: f64,
    /// Velocity of a node a split inserts: `"material"` (the material velocity, the default)
    /// or `"nodal"` (the plain interpolation of the two node velocities).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub split_velocity: Option<String>,
    /// Deployed length at which every drum stops (m), above the initial length; none: reel
    /// out to the end.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub target_length_m: Option<f64>,
    /// Duration of the linear ramps of the reel speed, up from the start and down before the
    /// target (s), >= 0; 0 or absent: an instant start.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ramp_s: Option<f64>,
    /// At most this many elements per tether (>= 1): a split beyond it merges two elements
    /// away from the drum first. Unbounded if absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_elements: Option<usize>,
    /// Deployed length at which reeling in stops (m), below the initial length; required
    /// when any drum reels in.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub min_length_m: Option<f64>,
    /// `L_min = ratio * L_s`: a drum element shorter than this merges into its neighbour;
    /// default [`Deployment::MIN_ELEMENT_RATIO`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub min_element_ratio: Option<f64>,
    /// `[t_s, speed_mps]` rows: the reel speed of every tether, linear between rows and held
    /// outside them, in place of `speed_mps` and `ramp_s`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub schedule: Option<Vec<[f64; 2]>>,
    /// Per-tether schedules, overriding `schedule` (or `speed_mps`) for one tether each.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub tether_schedule: Vec<TetherSchedule>,
}

impl Deployment {
    /// `min_element_ratio`'s default: a drum element shorter than half an element merges,
    /// leaving one of about 1.5 `L_s`; below the paper's `L_max` = 1.65 `L_s`, so a merge
    /// never calls for a split, and above the 0.65 `L_s` a split leaves, so a split never
    /// calls for a merge.
    pub const MIN_ELEMENT_RATIO: f64 = 0.5;

    /// The speed table tether `j` (from 0) runs, if not the trapezoid of `speed_mps`.
    pub fn schedule_of(&self, j: usize) -> Option<&[[f64; 2]]> {
        self.tether_schedule
            .iter()
            .rev()
            .find(|s| s.tether == j + 1)
            .map(|s| s.schedule.as_slice())
            .or(self.schedule.as_deref())
    }
}

/// `[[deployment.tether_schedule]]`: one tether's own speed table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TetherSchedule {
    /// Tether number, 1 to `tether.count`.
    pub tether: usize,
    /// `[t_s, speed_mps]` rows, as `deployment.schedule`.
    pub schedule: Vec<[f64; 2]>,
}

/// Thrust at the remote units.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Thrust {
    /// Tangential force on each remote unit along the spin direction at its anchor (the
    /// `"constant"` law's force).
    pub force_n: f64,
    /// `"constant"` (the default), `"coriolis"` (cancels the Coriolis moment of deployment
    /// on the remote unit and the tether) or `"libration"` (Coriolis plus feedback on the
    /// in-plane angle and its rate).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub law: Option<String>,
    /// Feedback gain on the in-plane angle (N/rad), `"libration"` only.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub k_alpha_n_per_rad: Option<f64>,
    /// Feedback gain on the in-plane angle's rate (N s/rad), `"libration"` only.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub k_rate_ns_per_rad: Option<f64>,
    /// Saturation of every law (N), >= 0; none: unlimited.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_force_n: Option<f64>,
    /// Sample period (s) of the laws that read the state (`"coriolis"`, `"libration"`): the
    /// law is evaluated on this clock and held in between; default [`Thrust::SAMPLE_S`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sample_s: Option<f64>,
}

impl Thrust {
    /// The default sample period of the Coriolis and libration laws (s): a 1 Hz controller,
    /// what a remote unit would fly, far faster than the libration (periods of minutes to
    /// hours).
    pub const SAMPLE_S: f64 = 1.0;

    /// The sample period of the thrust law, none for the constant law (which reads nothing).
    pub fn sample_period(&self) -> Option<f64> {
        match self.law.as_deref().unwrap_or("constant") {
            "constant" => None,
            _ => Some(self.sample_s.unwrap_or(Self::SAMPLE_S)),
        }
    }
}

/// The 2-stage Gauss-Legendre integrator and its Newton iteration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Integrator {
    /// Time step (s).
    pub dt_s: f64,
    /// End time (s).
    pub t_end_s: f64,
    /// Newton converged when `|g| / n <= tolerance`.
    pub tolerance: f64,
    /// Newton iterations allowed per step before the run fails.
    pub max_iterations: usize,
    /// Most steps a run may take, checked before it starts (fixed step: `t_end_s / dt_s`);
    /// default [`super::estimate::DEFAULT_MAX_STEPS`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_steps: Option<f64>,
    /// LU of the Newton matrix: `"auto"` (the default: sparse below 512 Newton unknowns, 256
    /// with adaptive steps, 2,048 with fixed steps and `refresh = "contraction"`, structured
    /// from there), `"structured"` (per-tether blocks and a Schur complement on
    /// the hub) or `"sparse"` (one general sparse LU).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub linear_solver: Option<String>,
    /// The precision in which the structured solver applies its factors: `"auto"` (the
    /// default: single where they take more than 8 MiB), `"double"` or `"single"` (each
    /// factorisation checked, double where the rounded one fails the check).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub factor_precision: Option<String>,
    /// `"fixed"`: constant `dt_s` (the paper's method, the default); `"adaptive"`: steps set
    /// by a local error estimate (step doubling), starting from `dt_s`.
    #[serde(default = "fixed")]
    pub step: String,
    /// Adaptive: relative tolerance of the local error per step.
    #[serde(default = "default_rtol")]
    pub rtol: f64,
    /// Adaptive: absolute tolerance of the local error per step (SI units of each state).
    #[serde(default = "default_atol")]
    pub atol: f64,
    /// Adaptive: smallest step (s); a step that would need less ends the run `failed`.
    #[serde(default = "default_dt_min")]
    pub dt_min_s: f64,
    /// Adaptive: largest step (s).
    #[serde(default = "default_dt_max")]
    pub dt_max_s: f64,
    /// Adaptive: which along-tether motion the error norm controls: `"remote_units"` (the
    /// default: the remote units' in, the inner nodes' element vibration out),
    /// `"transverse"` (only the motion transverse to the tethers) or `"full"` (all of it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub error_norm: Option<String>,
    /// When Newton refactorises its reused Jacobian: `"cost"` (rent or buy: once the extra
    /// iterations the reused factors cost would exceed `refresh_cost`) or `"contraction"`
    /// (when an iteration leaves more than `refresh_contraction` of the residual). Unset:
    /// `"cost"` for the fixed step, `"contraction"` adaptive, or the rule whose parameter is
    /// set: each measures as fast or faster there on the built-in cases (BENCHMARKS.md).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub refresh: Option<String>,
    /// The `"contraction"` rule's fraction (default 0.01 for the fixed step, 0.9 adaptive).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub refresh_contraction: Option<f64>,
    /// The `"cost"` rule's price of a refactorisation, in Newton iterations (default 32).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub refresh_cost: Option<f64>,
    /// At most this many Newton solves in a row whose predictor met the tolerance accept their
    /// one correction without evaluating the residual after it (0: every correction checked).
    /// Unset: [`crate::integrate::newton::DEFAULT_MAX_UNCHECKED`], and 0 on meshes with
    /// unresolved slack/taut switches.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub unchecked_corrections: Option<u32>,
}

/// The two refresh rules of [`Integrator::refresh`].
pub const REFRESH_RULES: [&str; 2] = ["cost", "contraction"];

impl Integrator {
    pub fn adaptive(&self) -> bool {
        self.step == "adaptive"
    }

    /// Whether Newton refreshes by the `"cost"` rule (else by contraction), as
    /// [`Self::refresh`] says.
    pub fn refresh_by_cost(&self) -> bool {
        match self.refresh.as_deref() {
            Some(rule) => rule == "cost",
            None if self.refresh_contraction.is_some() => false,
            None if self.refresh_cost.is_some() => true,
            None => !self.adaptive(),
        }
    }
}

pub(crate) fn fixed() -> String {
    "fixed".into()
}

pub(crate) fn default_rtol() -> f64 {
    1e-6
}

pub(crate) fn default_atol() -> f64 {
    1e-8
}

pub(crate) fn default_dt_min() -> f64 {
    1e-9
}

pub(crate) fn default_dt_max() -> f64 {
    10.0
}

/// What is written, and how often (simulated seconds).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Output {
    /// One timeseries row per interval.
    pub interval_s: f64,
    /// Atomic checkpoint of the whole state every this many simulated seconds (off if absent).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub checkpoint_interval_s: Option<f64>,
    /// One VTK PolyData snapshot every this many simulated seconds (off if absent).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub vtk_interval_s: Option<f64>,
    /// Frame of the VTK snapshots: `"hub"` (body axes about the hub centre, the default) or
    /// `"encke"` (non-rotating axes translating with the reference orbit).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub vtk_frame: Option<String>,
    /// VTK snapshots with their arrays as raw binary appended data (smaller and faster for
    /// large meshes) instead of ASCII. Default false.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub vtk_binary: bool,
    /// Node positions in the hub frame (`geometry.csv`) every this many simulated seconds
    /// (off if absent).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub geometry_interval_s: Option<f64>,
    /// Most bytes of output a run may write (its CSV files and VTK snapshots, estimated
    /// before it starts); default [`super::estimate::DEFAULT_MAX_BYTES`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_bytes: Option<f64>,
}

/// A tether whose drum stops at `time_s`: it deploys no more; its thrust law keeps working
/// unless `thrust_off`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Jam {
    /// Tether number, from 1.
    pub tether: usize,
    /// When it jams (s), inside (0, integrator.t_end_s).
    pub time_s: f64,
    /// `true`: the jam also switches this tether's thrust off (the paper's case J), until its
    /// release. Default false: the thrust law keeps working.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub thrust_off: Option<bool>,
    /// When the jam clears (s), after `time_s`: the drum runs its speed profile again from
    /// then, for what is left of the target. Default: never.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub release_s: Option<f64>,
}

/// A tether that breaks at `time_s`, `fraction` of its deployed length out from the drum or at
/// the material coordinate `p_m`: the outer part leaves with its remote unit as a free body,
/// the inner part stays on the drum with a free end.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Cut {
    /// Tether number, from 1.
    pub tether: usize,
    /// When it breaks (s), inside (0, integrator.t_end_s).
    pub time_s: f64,
    /// Where: this fraction of the deployed (unstretched) length from the drum, in (0, 1);
    /// or
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fraction: Option<f64>,
    /// the material coordinate (m) of the cut: the tether's initial material runs from 0 at
    /// the drum to its initial length at the remote unit, what the drum pays out after it
    /// below 0. It must be out of the drum at `time_s`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub p_m: Option<f64>,
}

/// Where a cut falls.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum CutPoint {
    /// A fraction of the deployed length out from the drum.
    Fraction(f64),
    /// A material coordinate (m).
    Material(f64),
}

impl Cut {
    /// Where it falls (validation makes it exactly one of `fraction` and `p_m`).
    pub fn point(&self) -> CutPoint {
        match (self.fraction, self.p_m) {
            (Some(f), _) => CutPoint::Fraction(f),
            (None, Some(p)) => CutPoint::Material(p),
            (None, None) => panic!("an unvalidated [[cut]]: neither fraction nor p_m"),
        }
    }
}

fn yes() -> bool {
    true
}

fn one() -> usize {
    1
}
