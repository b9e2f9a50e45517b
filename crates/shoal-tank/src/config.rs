//! Tank configuration (serde, for scenario files).

use serde::{Deserialize, Serialize};

use crate::TankError;

/// How the Fossen model drives the rapier bodies (see the crate docs for the measurements).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Coupling {
    /// Default. Each substep the tank integrates the Fossen model with RK4 from the current
    /// state, hands rapier the velocity that carries the body to the RK4 pose, and lets
    /// rapier's contact solver change it. A body that no contact touched lands exactly on the
    /// RK4 state; a touched one takes rapier's pose plus the contact's change of velocity.
    /// Free motion equals `shoal_dynamics::rk4_step` to rounding.
    #[default]
    Rk4,
    /// The approach of the design notes: each substep the tank computes ν̇ from the Fossen
    /// model, applies the force/torque that gives that acceleration with the body's rigid mass
    /// and inertia, and lets rapier integrate (semi-implicit Euler, first order in the substep).
    RapierForces,
}

fn default_substep() -> f64 {
    0.01
}
fn default_restitution() -> f64 {
    0.4
}
fn default_friction() -> f64 {
    0.3
}
fn default_wall_height() -> f64 {
    1.0
}
fn yes() -> bool {
    true
}
fn default_command_timeout() -> f64 {
    1.0
}

/// A box tank centred on the NED origin: x ∈ [−L/2, L/2], y ∈ [−W/2, W/2], water from the
/// surface z = 0 down to the floor z = depth.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TankConfig {
    /// Inner length (along x, north) and width (along y, east), m.
    pub size_m: [f64; 2],
    /// Water depth (floor at z = depth), m.
    pub depth_m: f64,
    /// Physics substep, s (default 0.01). `Tank::step` advances by whole substeps.
    #[serde(default = "default_substep")]
    pub substep_s: f64,
    /// Coefficient of restitution of hulls and walls (default 0.4: hard plastic frames).
    #[serde(default = "default_restitution")]
    pub restitution: f64,
    /// Coulomb friction coefficient of hulls and walls (default 0.3).
    #[serde(default = "default_friction")]
    pub friction: f64,
    /// How far the walls rise above the surface, m (default 1).
    #[serde(default = "default_wall_height")]
    pub wall_height_above_surface_m: f64,
    #[serde(default)]
    pub coupling: Coupling,
    /// With [`Coupling::Rk4`], skip rapier's pipeline on substeps where no hull can reach a
    /// wall, the floor or another hull (a conservative bounding-volume test); free motion does
    /// not depend on rapier there, so the results are the same, only faster. Default true.
    #[serde(default = "yes")]
    pub skip_idle_physics: bool,
    /// The actuators' command watchdog, s of sim time (default 1): a vehicle whose last
    /// thrust or wrench command is older than this gets zero thrust until the next one, so a
    /// vehicle whose agent died stops thrusting (as ArduSub's pilot-input failsafe does).
    /// `inf` turns it off (a physics test that holds one command).
    #[serde(default = "default_command_timeout")]
    pub command_timeout_s: f64,
}

impl Default for TankConfig {
    fn default() -> Self {
        Self {
            size_m: [20.0, 10.0],
            depth_m: 5.0,
            substep_s: default_substep(),
            restitution: default_restitution(),
            friction: default_friction(),
            wall_height_above_surface_m: default_wall_height(),
            coupling: Coupling::default(),
            skip_idle_physics: true,
            command_timeout_s: default_command_timeout(),
        }
    }
}

impl TankConfig {
    /// A tank of the given inner size and depth with default physics settings.
    pub fn new(size_m: [f64; 2], depth_m: f64) -> Self {
        Self {
            size_m,
            depth_m,
            ..Self::default()
        }
    }

    /// The same tank without the command watchdog: a command holds until the next one.
    pub fn without_watchdog(self) -> Self {
        Self {
            command_timeout_s: f64::INFINITY,
            ..self
        }
    }

    pub fn validate(&self) -> Result<(), TankError> {
        let bad = |field: &str, v: f64, what: &str| TankError::Config {
            field: field.to_owned(),
            message: format!("must be {what}, got {v}"),
        };
        let positive = |field: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(bad(field, v, "finite and > 0"))
            }
        };
        positive("size_m[0]", self.size_m[0])?;
        positive("size_m[1]", self.size_m[1])?;
        positive("depth_m", self.depth_m)?;
        positive("substep_s", self.substep_s)?;
        if self.command_timeout_s.is_nan() || self.command_timeout_s <= 0.0 {
            return Err(bad(
                "command_timeout_s",
                self.command_timeout_s,
                "> 0 (inf: no watchdog)",
            ));
        }
        positive(
            "wall_height_above_surface_m",
            self.wall_height_above_surface_m,
        )?;
        if self.substep_s > 0.1 {
            return Err(bad("substep_s", self.substep_s, "at most 0.1 s"));
        }
        if !(self.restitution.is_finite() && (0.0..=1.0).contains(&self.restitution)) {
            return Err(bad("restitution", self.restitution, "in [0, 1]"));
        }
        if !(self.friction.is_finite() && self.friction >= 0.0) {
            return Err(bad("friction", self.friction, "finite and ≥ 0"));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_with_defaults() {
        let c: TankConfig = toml::from_str("size_m = [12.0, 6.0]\ndepth_m = 4.0\n").unwrap();
        assert_eq!(c.substep_s, 0.01);
        assert_eq!(c.coupling, Coupling::Rk4);
        c.validate().unwrap();
        let c: TankConfig =
            toml::from_str("size_m = [12.0, 6.0]\ndepth_m = 4.0\ncoupling = \"rapier_forces\"\n")
                .unwrap();
        assert_eq!(c.coupling, Coupling::RapierForces);
        let e = toml::from_str::<TankConfig>("size_m = [1.0, 1.0]\ndepth_m = 1.0\ndepht = 2\n")
            .unwrap_err();
        assert!(e.to_string().contains("depht"), "{e}");
    }

    #[test]
    fn validation_names_the_field() {
        let e = TankConfig {
            depth_m: -1.0,
            ..TankConfig::default()
        }
        .validate()
        .unwrap_err();
        assert!(e.to_string().contains("depth_m"), "{e}");
        let e = TankConfig {
            restitution: 2.0,
            ..TankConfig::default()
        }
        .validate()
        .unwrap_err();
        assert!(e.to_string().contains("restitution"), "{e}");
    }
}
