//! Vehicle parameter files (TOML). Every number carries its unit in its key; the `provenance`
//! table says where each group of numbers comes from (a citation or an estimate's derivation).
//!
//! Conventions: SNAME/Fossen, NED earth frame, body frame forward-starboard-down. Added-mass and
//! damping coefficients are given as positive magnitudes (the SNAME derivatives are negative).

use std::collections::BTreeMap;
use std::path::Path;

use serde::{Deserialize, Serialize};

/// Standard gravity used to convert kgf thrust tables to newtons.
pub const STANDARD_GRAVITY_M_S2: f64 = 9.806_65;

/// One vehicle parameter file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VehicleParams {
    /// Short identifier used in scenarios, e.g. `"bluerov2-heavy"`.
    pub id: String,
    /// Human name.
    pub name: String,
    pub rigid_body: RigidBody,
    pub hull: Hull,
    pub added_mass: SixDof,
    pub linear_damping: SixDof,
    pub quadratic_damping: SixDof,
    #[serde(default)]
    pub thrusters: Vec<ThrusterParams>,
    /// Where each group of numbers comes from, keyed by table name.
    pub provenance: BTreeMap<String, String>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RigidBody {
    pub mass_kg: f64,
    /// Displaced volume ∇.
    pub volume_m3: f64,
    pub water_density_kg_m3: f64,
    pub gravity_m_s2: f64,
    /// Principal moments of inertia about the centre of gravity (Ix, Iy, Iz).
    pub inertia_kg_m2: [f64; 3],
    /// Centre of gravity in the body frame, relative to the body origin (CO).
    pub r_g_m: [f64; 3],
    /// Centre of buoyancy in the body frame.
    pub r_b_m: [f64; 3],
}

/// Hull box for collisions and the surface breach (length along x, width along y, height along z).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Hull {
    pub size_m: [f64; 3],
}

/// A per-DOF coefficient set in the order (surge, sway, heave, roll, pitch, yaw).
/// Units: kg or N/(m/s) or N/(m/s)² for translations, kg·m², N·m/(rad/s), N·m/(rad/s)² for rotations.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SixDof {
    pub surge: f64,
    pub sway: f64,
    pub heave: f64,
    pub roll: f64,
    pub pitch: f64,
    pub yaw: f64,
}

impl SixDof {
    pub fn to_array(self) -> [f64; 6] {
        [
            self.surge, self.sway, self.heave, self.roll, self.pitch, self.yaw,
        ]
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ThrusterParams {
    pub name: String,
    /// Position of the propeller in the body frame.
    pub position_m: [f64; 3],
    /// Direction of positive thrust in the body frame (normalised on load).
    pub direction: [f64; 3],
    /// Largest forward thrust (> 0).
    pub max_forward_n: f64,
    /// Largest reverse thrust, as a positive magnitude.
    pub max_reverse_n: f64,
    /// First-order motor lag time constant.
    pub time_constant_s: f64,
    /// Optional measured command → thrust table (e.g. the Blue Robotics T200 PWM curve).
    #[serde(default)]
    pub curve: Option<ThrustCurveParams>,
}

/// A monotone table of PWM pulse width (µs) to thrust (kgf), linearly interpolated.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ThrustCurveParams {
    pub pwm_us: Vec<f64>,
    pub thrust_kgf: Vec<f64>,
}

/// Why a parameter file was refused.
#[derive(Debug, thiserror::Error)]
pub enum ParamsError {
    #[error("{file}: cannot read: {source}")]
    Io {
        file: String,
        #[source]
        source: std::io::Error,
    },
    #[error("{file}: {message}")]
    Parse { file: String, message: String },
    #[error("{file}: field `{field}`: {message}")]
    Invalid {
        file: String,
        field: String,
        message: String,
    },
    #[error(
        "unknown built-in vehicle `{0}` (built-in: {list})",
        list = BUILTIN_IDS.join(", ")
    )]
    UnknownBuiltin(String),
}

/// The vehicles shipped with shoal.
pub const BUILTIN_IDS: &[&str] = &["lirmia3", "bluerov2-heavy"];

fn builtin_source(id: &str) -> Option<(&'static str, &'static str)> {
    match id {
        "lirmia3" => Some((
            "vehicles/lirmia3.toml",
            include_str!("../vehicles/lirmia3.toml"),
        )),
        "bluerov2-heavy" => Some((
            "vehicles/bluerov2-heavy.toml",
            include_str!("../vehicles/bluerov2-heavy.toml"),
        )),
        _ => None,
    }
}

impl VehicleParams {
    /// A built-in parameter set by id (see [`BUILTIN_IDS`]).
    pub fn builtin(id: &str) -> Result<Self, ParamsError> {
        let (file, text) =
            builtin_source(id).ok_or_else(|| ParamsError::UnknownBuiltin(id.to_owned()))?;
        Self::from_toml_str(text, file)
    }

    /// What a scenario's or an agent file's `model` names: a built-in id, or a parameter
    /// file (`*.toml` or a path with `/`) relative to `base`.
    pub fn by_name_or_file(model: &str, base: &Path) -> Result<Self, String> {
        if BUILTIN_IDS.contains(&model) {
            return Self::builtin(model).map_err(|e| e.to_string());
        }
        if !(model.ends_with(".toml") || model.contains('/')) {
            return Err(format!(
                "unknown vehicle `{model}`: expected one of {} or a parameter file (*.toml)",
                BUILTIN_IDS.join(", ")
            ));
        }
        Self::load(&base.join(model)).map_err(|e| e.to_string())
    }

    /// Loads and validates a parameter file.
    pub fn load(path: &Path) -> Result<Self, ParamsError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| ParamsError::Io {
            file: file.clone(),
            source,
        })?;
        Self::from_toml_str(&text, &file)
    }

    /// Parses and validates TOML text; `file` names it in errors. TOML errors carry line and
    /// column; unknown keys are errors.
    pub fn from_toml_str(text: &str, file: &str) -> Result<Self, ParamsError> {
        let params: Self = toml::from_str(text).map_err(|e| ParamsError::Parse {
            file: file.to_owned(),
            message: e.to_string(),
        })?;
        params.validate(file)?;
        Ok(params)
    }

    /// Checks physical sanity; names the offending field.
    pub fn validate(&self, file: &str) -> Result<(), ParamsError> {
        let bad = |field: &str, message: String| ParamsError::Invalid {
            file: file.to_owned(),
            field: field.to_owned(),
            message,
        };
        let positive = |field: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(bad(field, format!("must be finite and > 0, got {v}")))
            }
        };
        let non_negative = |field: &str, v: f64| {
            if v.is_finite() && v >= 0.0 {
                Ok(())
            } else {
                Err(bad(field, format!("must be finite and ≥ 0, got {v}")))
            }
        };
        let finite3 = |field: &str, v: [f64; 3]| {
            if v.iter().all(|x| x.is_finite()) {
                Ok(())
            } else {
                Err(bad(field, format!("must be finite, got {v:?}")))
            }
        };
        if self.id.is_empty()
            || !self
                .id
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
        {
            return Err(bad(
                "id",
                format!(
                    "must be non-empty ASCII letters, digits, '-' or '_', got {:?}",
                    self.id
                ),
            ));
        }
        let rb = &self.rigid_body;
        positive("rigid_body.mass_kg", rb.mass_kg)?;
        positive("rigid_body.volume_m3", rb.volume_m3)?;
        positive("rigid_body.water_density_kg_m3", rb.water_density_kg_m3)?;
        positive("rigid_body.gravity_m_s2", rb.gravity_m_s2)?;
        for (i, axis) in ["x", "y", "z"].iter().enumerate() {
            positive(
                &format!("rigid_body.inertia_kg_m2[{i}] (I{axis})"),
                rb.inertia_kg_m2[i],
            )?;
        }
        finite3("rigid_body.r_g_m", rb.r_g_m)?;
        finite3("rigid_body.r_b_m", rb.r_b_m)?;
        for (i, s) in self.hull.size_m.iter().enumerate() {
            positive(&format!("hull.size_m[{i}]"), *s)?;
        }
        for (table, set) in [
            ("added_mass", &self.added_mass),
            ("linear_damping", &self.linear_damping),
            ("quadratic_damping", &self.quadratic_damping),
        ] {
            for (name, v) in ["surge", "sway", "heave", "roll", "pitch", "yaw"]
                .iter()
                .zip(set.to_array())
            {
                non_negative(&format!("{table}.{name}"), v)?;
            }
        }
        for (i, t) in self.thrusters.iter().enumerate() {
            let f = |k: &str| format!("thrusters[{i}] ({}).{k}", t.name);
            finite3(&f("position_m"), t.position_m)?;
            finite3(&f("direction"), t.direction)?;
            let n = t.direction.iter().map(|x| x * x).sum::<f64>().sqrt();
            if n < 1e-9 {
                return Err(bad(&f("direction"), "must be a non-zero vector".into()));
            }
            positive(&f("max_forward_n"), t.max_forward_n)?;
            positive(&f("max_reverse_n"), t.max_reverse_n)?;
            non_negative(&f("time_constant_s"), t.time_constant_s)?;
            if let Some(c) = &t.curve {
                if c.pwm_us.len() != c.thrust_kgf.len() || c.pwm_us.len() < 2 {
                    return Err(bad(
                        &f("curve"),
                        format!(
                            "pwm_us and thrust_kgf need the same length ≥ 2, got {} and {}",
                            c.pwm_us.len(),
                            c.thrust_kgf.len()
                        ),
                    ));
                }
                let finite = c.pwm_us.iter().chain(&c.thrust_kgf).all(|x| x.is_finite());
                let pwm_up = c.pwm_us.windows(2).all(|w| w[1] > w[0]);
                let thrust_up = c.thrust_kgf.windows(2).all(|w| w[1] >= w[0]);
                if !(finite && pwm_up && thrust_up) {
                    return Err(bad(
                        &f("curve"),
                        "pwm_us must be strictly increasing and thrust_kgf non-decreasing (finite)"
                            .into(),
                    ));
                }
            }
        }
        for key in [
            "rigid_body",
            "added_mass",
            "linear_damping",
            "quadratic_damping",
            "hull",
        ] {
            if !self.provenance.contains_key(key) {
                return Err(bad(
                    &format!("provenance.{key}"),
                    "every parameter group needs its source or the derivation of its estimate"
                        .into(),
                ));
            }
        }
        if !self.thrusters.is_empty() && !self.provenance.contains_key("thrusters") {
            return Err(bad(
                "provenance.thrusters",
                "thrusters need their source".into(),
            ));
        }
        Ok(())
    }

    /// Weight W = m g.
    pub fn weight_n(&self) -> f64 {
        self.rigid_body.mass_kg * self.rigid_body.gravity_m_s2
    }

    /// Buoyancy B = ρ g ∇.
    pub fn buoyancy_n(&self) -> f64 {
        let rb = &self.rigid_body;
        rb.water_density_kg_m3 * rb.gravity_m_s2 * rb.volume_m3
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builtins_load() {
        for id in BUILTIN_IDS {
            let p = VehicleParams::builtin(id).unwrap();
            assert_eq!(&p.id, id);
        }
    }

    #[test]
    fn bluerov2_weight_and_buoyancy_match_the_reference() {
        let p = VehicleParams::builtin("bluerov2-heavy").unwrap();
        assert!((p.weight_n() - 132.435).abs() < 1e-9);
        assert!((p.buoyancy_n() - 131.454).abs() < 1e-9);
    }

    #[test]
    fn lirmia3_net_buoyancy_matches_the_float_experiment() {
        // Three 8 cm floats (≈ 7.9 N) raise buoyancy by ~200 %: nominal net ≈ +3.9 N.
        let p = VehicleParams::builtin("lirmia3").unwrap();
        let net = p.buoyancy_n() - p.weight_n();
        assert!((net - 3.9).abs() < 0.2, "net buoyancy {net} N");
    }

    #[test]
    fn unknown_key_names_line_and_key() {
        let text = include_str!("../vehicles/bluerov2-heavy.toml").replace("mass_kg", "mass_kgs");
        let err = VehicleParams::from_toml_str(&text, "bad.toml")
            .unwrap_err()
            .to_string();
        assert!(err.starts_with("bad.toml:"), "{err}");
        assert!(err.contains("mass_kgs"), "{err}");
        assert!(err.contains("line"), "{err}");
    }

    #[test]
    fn negative_mass_names_the_field() {
        let text = include_str!("../vehicles/bluerov2-heavy.toml")
            .replace("mass_kg = 13.5", "mass_kg = -13.5");
        let err = VehicleParams::from_toml_str(&text, "bad.toml")
            .unwrap_err()
            .to_string();
        assert!(err.contains("rigid_body.mass_kg"), "{err}");
    }

    #[test]
    fn missing_provenance_is_refused() {
        let text = include_str!("../vehicles/lirmia3.toml")
            .replace("\nadded_mass = ", "\nadded_mass_x = ");
        let err = VehicleParams::from_toml_str(&text, "x.toml")
            .unwrap_err()
            .to_string();
        assert!(err.contains("provenance.added_mass"), "{err}");
    }
}
