//! Sensor models: what a controller sees instead of the true state.
//!
//! Each channel has its own sample period, Gaussian noise σ, constant bias, quantization step and
//! dropout probability, and its own random stream: a ChaCha8 generator seeded with the vehicle's
//! seed, one stream per channel ([`Channel`] order), so that enabling or sampling one sensor never
//! changes another's noise, and the same seed gives the same readings bit for bit.
//!
//! A reading is `quantize(true value + bias + σ·N(0,1))`; angles (yaw) are wrapped to (−π, π]
//! after that. A channel with period T samples on the tick grid k·T: [`SensorSuite::sample`]
//! returns a value for it only when a grid point has passed since its last reading (and the
//! reading did not drop out), so a controller polling faster than a sensor sees `None` for it
//! in between.
//!
//! Defaults are realistic for a small ROV in a tank (all editable in a scenario file):
//!
//! | channel | hardware it stands for | period | σ | quantization |
//! |---|---|---|---|---|
//! | yaw | AHRS / compass heading | 0.02 s (50 Hz) | 0.5° (8.7 mrad) | 0.1° |
//! | yaw rate | MEMS gyro z | 0.01 s (100 Hz) | 0.2°/s (3.5 mrad/s) | — |
//! | roll, pitch | AHRS | 0.02 s | 0.2° (3.5 mrad) | 0.1° |
//! | depth | pressure sensor (e.g. a 30 bar MS5837: 0.2 mbar ≈ 2 mm resolution, ~1 cm noise) | 0.04 s | 1 cm | 2 mm |
//! | position | USBL / acoustic fix, off by default | 1 s | 5 cm | — , 5 % dropouts |
//! | velocity | full body velocity ν (DVL + gyro), off by default; for fully actuated 6-DOF runs | 0.01 s | 5 mm/s, 5 mrad/s | — |
//!
//! Biases default to 0 so that runs are unbiased unless a scenario asks for it.
//!
//! **Outages.** A channel's `outage = { start_s = 20.0, end_s = 30.0 }` (simulated time, the
//! half-open window `[start_s, end_s)` of the disturbances; `end_s` defaults to forever) makes
//! it read nothing in that window: a pressure sensor unplugged, a blocked port, a DVL that lost
//! bottom lock. A channel without one is unchanged. The channel's random stream draws the same
//! numbers in an outage as outside it, so the readings after it are those of a run without it.
//!
//! ```toml
//! [vehicles.sensors.depth]
//! period_s = 0.04
//! noise_std = 0.01
//! outage = { start_s = 20.0, end_s = 30.0 }
//! ```

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};
pub use shoal_msgs::SensorSample;
use std::f64::consts::PI;

use shoal_dynamics::{State, wrap_angle};

/// One sensor channel's error model.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ChannelConfig {
    /// Whether the channel exists at all (default true when the table is written).
    #[serde(default = "yes")]
    pub enabled: bool,
    /// Sample period, s (rounded to whole physics substeps, at least one).
    pub period_s: f64,
    /// Standard deviation of the white Gaussian noise, in the channel's unit.
    pub noise_std: f64,
    /// Constant bias added to every component, in the channel's unit.
    #[serde(default)]
    pub bias: f64,
    /// Quantization step (0: none).
    #[serde(default)]
    pub quantization: f64,
    /// Probability that a due reading is lost.
    #[serde(default)]
    pub dropout_probability: f64,
    /// A window of simulated time in which the channel reads nothing (none by default).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub outage: Option<Outage>,
}

fn forever() -> f64 {
    f64::INFINITY
}

/// A sensor outage over `[start_s, end_s)` of simulated time (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Outage {
    pub start_s: f64,
    #[serde(default = "forever")]
    pub end_s: f64,
}

/// Tolerance on window edges, s, as for the disturbances: substep times k·h carry rounding.
const EDGE_EPS_S: f64 = 1e-9;

impl Outage {
    /// Out at time `t_s`.
    pub fn covers(&self, t_s: f64) -> bool {
        t_s >= self.start_s - EDGE_EPS_S && t_s < self.end_s - EDGE_EPS_S
    }
}

impl ChannelConfig {
    const fn on(period_s: f64, noise_std: f64, quantization: f64) -> Self {
        Self {
            enabled: true,
            period_s,
            noise_std,
            bias: 0.0,
            quantization,
            dropout_probability: 0.0,
            outage: None,
        }
    }

    /// A perfect channel sampled every substep (for tests and idealised runs).
    pub const fn ideal() -> Self {
        Self::on(0.0, 0.0, 0.0)
    }

    /// This channel switched off.
    pub const fn disabled(self) -> Self {
        Self {
            enabled: false,
            ..self
        }
    }

    fn validate(&self, name: &str) -> Result<(), String> {
        let check = |field: &str, v: f64, ok: bool| {
            if v.is_finite() && ok {
                Ok(())
            } else {
                Err(format!("sensors.{name}.{field}: invalid value {v}"))
            }
        };
        check("period_s", self.period_s, self.period_s >= 0.0)?;
        check("noise_std", self.noise_std, self.noise_std >= 0.0)?;
        check("bias", self.bias, true)?;
        check("quantization", self.quantization, self.quantization >= 0.0)?;
        check(
            "dropout_probability",
            self.dropout_probability,
            (0.0..=1.0).contains(&self.dropout_probability),
        )?;
        if let Some(o) = &self.outage {
            check("outage.start_s", o.start_s, true)?;
            if o.end_s.is_nan() || o.end_s <= o.start_s {
                return Err(format!(
                    "sensors.{name}.outage.end_s: must be after start_s ({}), got {}",
                    o.start_s, o.end_s
                ));
            }
        }
        Ok(())
    }
}

fn yes() -> bool {
    true
}
fn default_yaw() -> ChannelConfig {
    ChannelConfig::on(0.02, 0.5f64.to_radians(), 0.1f64.to_radians())
}
fn default_yaw_rate() -> ChannelConfig {
    ChannelConfig::on(0.01, 0.2f64.to_radians(), 0.0)
}
fn default_roll_pitch() -> ChannelConfig {
    ChannelConfig::on(0.02, 0.2f64.to_radians(), 0.1f64.to_radians())
}
fn default_depth() -> ChannelConfig {
    ChannelConfig::on(0.04, 0.01, 0.002)
}
fn default_position() -> ChannelConfig {
    ChannelConfig {
        dropout_probability: 0.05,
        ..ChannelConfig::on(1.0, 0.05, 0.0)
    }
    .disabled()
}
fn default_velocity() -> ChannelConfig {
    ChannelConfig::on(0.01, 0.005, 0.0).disabled()
}

/// A vehicle's sensors. Missing keys in a file take the defaults of the module docs.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorConfig {
    /// Heading ψ, rad.
    #[serde(default = "default_yaw")]
    pub yaw: ChannelConfig,
    /// Body yaw rate r, rad/s.
    #[serde(default = "default_yaw_rate")]
    pub yaw_rate: ChannelConfig,
    /// Roll φ and pitch θ, rad.
    #[serde(default = "default_roll_pitch")]
    pub roll_pitch: ChannelConfig,
    /// Depth z of the body origin from pressure, m.
    #[serde(default = "default_depth")]
    pub depth: ChannelConfig,
    /// NED position (x, y, z), m.
    #[serde(default = "default_position")]
    pub position: ChannelConfig,
    /// Body velocity ν = (u, v, w, p, q, r), m/s and rad/s.
    #[serde(default = "default_velocity")]
    pub velocity: ChannelConfig,
}

impl Default for SensorConfig {
    fn default() -> Self {
        Self {
            yaw: default_yaw(),
            yaw_rate: default_yaw_rate(),
            roll_pitch: default_roll_pitch(),
            depth: default_depth(),
            position: default_position(),
            velocity: default_velocity(),
        }
    }
}

impl SensorConfig {
    /// Every channel enabled, noiseless, unbiased and sampled every substep.
    pub fn ideal() -> Self {
        let c = ChannelConfig::ideal();
        Self {
            yaw: c,
            yaw_rate: c,
            roll_pitch: c,
            depth: c,
            position: c,
            velocity: c,
        }
    }

    fn channels(&self) -> [(&'static str, &ChannelConfig); Channel::COUNT] {
        [
            ("yaw", &self.yaw),
            ("yaw_rate", &self.yaw_rate),
            ("roll_pitch", &self.roll_pitch),
            ("depth", &self.depth),
            ("position", &self.position),
            ("velocity", &self.velocity),
        ]
    }

    /// Checks every channel; the error names `sensors.<channel>.<field>`.
    pub fn validate(&self) -> Result<(), String> {
        for (name, c) in self.channels() {
            c.validate(name)?;
        }
        Ok(())
    }
}

/// The channels, in stream order.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Channel {
    Yaw,
    YawRate,
    RollPitch,
    Depth,
    Position,
    Velocity,
}

impl Channel {
    const COUNT: usize = 6;
    const ALL: [Channel; Self::COUNT] = [
        Channel::Yaw,
        Channel::YawRate,
        Channel::RollPitch,
        Channel::Depth,
        Channel::Position,
        Channel::Velocity,
    ];
}

#[derive(Debug, Clone)]
struct ChannelState {
    config: ChannelConfig,
    period_ticks: u64,
    /// First tick at which the next reading is due.
    next_due_tick: u64,
    /// The physics substep, s (a tick's time, for the outage window).
    substep_s: f64,
    rng: ChaCha8Rng,
}

impl ChannelState {
    fn new(config: ChannelConfig, substep_s: f64, seed: u64, stream: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(stream);
        Self {
            config,
            period_ticks: ((config.period_s / substep_s).round() as u64).max(1),
            next_due_tick: 0,
            substep_s,
            rng,
        }
    }

    /// Some reading if due, not dropped and not in an outage; `truth` is filled with noisy
    /// values in place.
    fn read<const N: usize>(&mut self, tick: u64, mut truth: [f64; N]) -> Option<[f64; N]> {
        if !self.config.enabled || tick < self.next_due_tick {
            return None;
        }
        self.next_due_tick = (tick / self.period_ticks + 1) * self.period_ticks;
        let c = self.config;
        // Always draw the same numbers per reading, dropped or not, so that a dropout does not
        // shift the noise of later readings.
        let dropped =
            c.dropout_probability > 0.0 && self.rng.random::<f64>() < c.dropout_probability;
        for x in truth.iter_mut() {
            let n: f64 = StandardNormal.sample(&mut self.rng);
            let mut y = *x + c.bias + c.noise_std * n;
            if c.quantization > 0.0 {
                y = (y / c.quantization).round() * c.quantization;
            }
            *x = y;
        }
        let out = c
            .outage
            .is_some_and(|o| o.covers(tick as f64 * self.substep_s));
        (!dropped && !out).then_some(truth)
    }
}

/// The sensors of one vehicle, with their random streams and sample clocks.
#[derive(Debug, Clone)]
pub struct SensorSuite {
    channels: Vec<ChannelState>,
}

impl SensorSuite {
    /// `seed` seeds every channel's stream; the physics substep sets the tick length.
    pub fn new(config: &SensorConfig, substep_s: f64, seed: u64) -> Self {
        let channels = config
            .channels()
            .iter()
            .zip(Channel::ALL)
            .map(|((_, c), ch)| ChannelState::new(**c, substep_s, seed, ch as u64))
            .collect();
        Self { channels }
    }

    /// Reads every due channel at `substep` (time `t_s`) from the true state, as the wire's
    /// sample of lockstep tick `tick`. Roll and pitch come from one AHRS channel. The velocity
    /// channel reads all of ν = (u, v, w, p, q, r): (u, v, w) go out as `velocity_body_m_s`
    /// with its (p, q, r) as the body rates; when it reads, its r is the `yaw_rate_rad_s` sent
    /// (the gyro's r is dropped), so that a controller sees one consistent ν.
    pub fn sample(&mut self, substep: u64, tick: u64, t_s: f64, truth: &State) -> SensorSample {
        let (eta, nu) = (&truth.eta, &truth.nu);
        let c = &mut self.channels;
        let roll_pitch = c[Channel::RollPitch as usize].read(substep, [eta[3], eta[4]]);
        let velocity =
            c[Channel::Velocity as usize].read(substep, [nu[0], nu[1], nu[2], nu[3], nu[4], nu[5]]);
        let mut out = SensorSample {
            tick,
            t_s,
            yaw_rad: c[Channel::Yaw as usize]
                .read(substep, [eta[5]])
                .map(|[y]| if y > -PI && y <= PI { y } else { wrap_angle(y) }),
            yaw_rate_rad_s: c[Channel::YawRate as usize]
                .read(substep, [nu[5]])
                .map(|[r]| r),
            roll_rad: roll_pitch.map(|r| r[0]),
            pitch_rad: roll_pitch.map(|r| r[1]),
            depth_m: c[Channel::Depth as usize]
                .read(substep, [eta[2]])
                .map(|[z]| z),
            position_ned_m: c[Channel::Position as usize].read(substep, [eta[0], eta[1], eta[2]]),
            roll_rate_rad_s: None,
            pitch_rate_rad_s: None,
            velocity_body_m_s: None,
        };
        if let Some([u, v, w, p, q, r]) = velocity {
            out.velocity_body_m_s = Some([u, v, w]);
            out.roll_rate_rad_s = Some(p);
            out.pitch_rate_rad_s = Some(q);
            out.yaw_rate_rad_s = Some(r);
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector6;

    fn truth() -> State {
        State {
            eta: Vector6::new(1.0, 2.0, 3.0, 0.1, -0.2, 3.1),
            nu: Vector6::new(0.3, 0.0, 0.1, 0.0, 0.0, 0.2),
        }
    }

    #[test]
    fn ideal_sensors_read_the_truth() {
        let mut s = SensorSuite::new(&SensorConfig::ideal(), 0.01, 7);
        let r = s.sample(0, 0, 0.0, &truth());
        assert_eq!(r.yaw_rad, Some(3.1));
        assert_eq!(r.yaw_rate_rad_s, Some(0.2));
        assert_eq!((r.roll_rad, r.pitch_rad), (Some(0.1), Some(-0.2)));
        assert_eq!(r.depth_m, Some(3.0));
        assert_eq!(r.position_ned_m, Some([1.0, 2.0, 3.0]));
        assert_eq!(r.velocity_body_m_s, Some([0.3, 0.0, 0.1]));
        assert_eq!(
            (r.roll_rate_rad_s, r.pitch_rate_rad_s),
            (Some(0.0), Some(0.0))
        );
    }

    #[test]
    fn noise_has_the_configured_sigma_and_bias() {
        let mut cfg = SensorConfig::ideal();
        cfg.depth = ChannelConfig {
            noise_std: 0.01,
            bias: 0.05,
            ..ChannelConfig::ideal()
        };
        let mut s = SensorSuite::new(&cfg, 0.01, 42);
        let n = 20_000;
        let xs: Vec<f64> = (0..n)
            .map(|k| s.sample(k, 0, 0.0, &truth()).depth_m.unwrap() - 3.0)
            .collect();
        let mean = xs.iter().sum::<f64>() / n as f64;
        let sd = (xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64).sqrt();
        assert!((mean - 0.05).abs() < 0.0005, "mean {mean}");
        assert!((sd - 0.01).abs() < 0.0005, "σ {sd}");
    }

    #[test]
    fn quantization_rounds_to_the_step() {
        let mut cfg = SensorConfig::ideal();
        cfg.depth.quantization = 0.25;
        let mut s = SensorSuite::new(&cfg, 0.01, 1);
        let mut t = truth();
        t.eta[2] = 3.13;
        assert_eq!(s.sample(0, 0, 0.0, &t).depth_m, Some(3.25));
        t.eta[2] = 3.12;
        assert_eq!(s.sample(1, 0, 0.0, &t).depth_m, Some(3.0));
    }

    #[test]
    fn yaw_is_wrapped_after_noise() {
        let mut cfg = SensorConfig::ideal();
        cfg.yaw.bias = 0.1;
        let mut s = SensorSuite::new(&cfg, 0.01, 1);
        let y = s.sample(0, 0, 0.0, &truth()).yaw_rad.unwrap();
        assert!((y - (3.2 - std::f64::consts::TAU)).abs() < 1e-12, "{y}");
    }

    #[test]
    fn rate_follows_the_tick_grid() {
        let mut cfg = SensorConfig::ideal();
        cfg.depth.period_s = 0.05; // 5 ticks at 10 ms
        let mut s = SensorSuite::new(&cfg, 0.01, 1);
        let due: Vec<u64> = (0..23)
            .filter(|&k| s.sample(k, 0, 0.0, &truth()).depth_m.is_some())
            .collect();
        assert_eq!(due, vec![0, 5, 10, 15, 20]);
        // Polled slower than the sensor: every poll gets a reading.
        let mut s = SensorSuite::new(&cfg, 0.01, 1);
        assert!((0..10).all(|k| s.sample(k * 18, 0, 0.0, &truth()).depth_m.is_some()));
    }

    #[test]
    fn dropout_rate_matches_probability() {
        let mut cfg = SensorConfig::ideal();
        cfg.yaw_rate.dropout_probability = 0.2;
        // A velocity reading would stand in for the gyro's r (see `sample`).
        cfg.velocity.enabled = false;
        let mut s = SensorSuite::new(&cfg, 0.01, 9);
        let n = 10_000;
        let lost = (0..n)
            .filter(|&k| s.sample(k, 0, 0.0, &truth()).yaw_rate_rad_s.is_none())
            .count();
        let p = lost as f64 / n as f64;
        assert!((p - 0.2).abs() < 0.015, "{p}");
    }

    #[test]
    fn an_outage_reads_nothing_in_its_window_and_leaves_the_rest_unchanged() {
        let mut cfg = SensorConfig::ideal();
        cfg.depth = ChannelConfig {
            period_s: 0.04,
            noise_std: 0.01,
            quantization: 0.002,
            dropout_probability: 0.1,
            ..ChannelConfig::ideal()
        };
        let mut out = cfg;
        out.depth.outage = Some(Outage {
            start_s: 1.0,
            end_s: 2.0,
        });
        out.validate().unwrap();
        let (mut a, mut b) = (
            SensorSuite::new(&cfg, 0.01, 11),
            SensorSuite::new(&out, 0.01, 11),
        );
        let mut read_in_window = 0;
        for k in 0..400 {
            let (ra, rb) = (a.sample(k, 0, 0.0, &truth()), b.sample(k, 0, 0.0, &truth()));
            if (100..200).contains(&k) {
                assert_eq!(rb.depth_m, None, "substep {k}");
                read_in_window += usize::from(ra.depth_m.is_some());
            } else {
                // Same readings (and dropouts) as without the outage, before and after it.
                assert_eq!(ra.depth_m, rb.depth_m, "substep {k}");
            }
            // Other channels never notice.
            assert_eq!(ra.yaw_rad, rb.yaw_rad);
        }
        assert!(read_in_window > 0, "the window had due readings");
        // Open-ended: out from start_s on.
        let forever: ChannelConfig =
            toml::from_str("period_s = 0.0\nnoise_std = 0.0\noutage = { start_s = 0.5 }\n")
                .unwrap();
        assert_eq!(forever.outage.unwrap().end_s, f64::INFINITY);
        cfg.depth = forever;
        let mut s = SensorSuite::new(&cfg, 0.01, 1);
        assert!(s.sample(49, 0, 0.0, &truth()).depth_m.is_some());
        assert!((50..500).all(|k| s.sample(k, 0, 0.0, &truth()).depth_m.is_none()));
    }

    #[test]
    fn a_bad_outage_is_refused_by_name() {
        let mut cfg = SensorConfig::default();
        cfg.depth.outage = Some(Outage {
            start_s: 3.0,
            end_s: 2.0,
        });
        let e = cfg.validate().unwrap_err();
        assert!(e.contains("sensors.depth.outage.end_s"), "{e}");
        cfg.depth.outage = Some(Outage {
            start_s: f64::NAN,
            end_s: 2.0,
        });
        let e = cfg.validate().unwrap_err();
        assert!(e.contains("sensors.depth.outage.start_s"), "{e}");
        let e = toml::from_str::<ChannelConfig>(
            "period_s = 0.1\nnoise_std = 0.0\noutage = { start_s = 1.0, until_s = 2.0 }\n",
        )
        .unwrap_err();
        assert!(e.to_string().contains("until_s"), "{e}");
        // Absent, it is not written back (files and summaries are unchanged).
        let text = toml::to_string(&SensorConfig::default().depth).unwrap();
        assert!(!text.contains("outage"), "{text}");
    }

    #[test]
    fn disabled_channel_reads_nothing_and_defaults_are_sane() {
        let cfg = SensorConfig::default();
        cfg.validate().unwrap();
        let mut s = SensorSuite::new(&cfg, 0.01, 3);
        let r = s.sample(0, 0, 0.0, &truth());
        assert!(r.position_ned_m.is_none() && r.velocity_body_m_s.is_none());
        assert!(r.yaw_rad.is_some() && r.depth_m.is_some());
        assert!((r.depth_m.unwrap() - 3.0).abs() < 0.06);
    }

    #[test]
    fn streams_are_independent_and_seeded() {
        let mut a = SensorConfig::ideal();
        a.depth.noise_std = 0.01;
        a.yaw.noise_std = 0.01;
        let mut b = a;
        b.yaw.enabled = false;
        let mut sa = SensorSuite::new(&a, 0.01, 5);
        let mut sb = SensorSuite::new(&b, 0.01, 5);
        let mut sc = SensorSuite::new(&a, 0.01, 6);
        for k in 0..50 {
            let (ra, rb, rc) = (
                sa.sample(k, 0, 0.0, &truth()),
                sb.sample(k, 0, 0.0, &truth()),
                sc.sample(k, 0, 0.0, &truth()),
            );
            assert_eq!(
                ra.depth_m, rb.depth_m,
                "yaw on or off must not move depth noise"
            );
            assert_ne!(ra.depth_m, rc.depth_m, "another seed, other noise");
        }
    }

    #[test]
    fn config_parses_with_defaults_and_rejects_unknown_keys() {
        let c: SensorConfig =
            toml::from_str("[depth]\nenabled = true\nperiod_s = 0.1\nnoise_std = 0.02\n").unwrap();
        assert_eq!(c.depth.period_s, 0.1);
        assert_eq!(c.yaw, SensorConfig::default().yaw);
        let e = toml::from_str::<SensorConfig>(
            "[depth]\nenabled = true\nperiod_s = 0.1\nnoise_std = 0.02\nsigma = 1\n",
        )
        .unwrap_err();
        assert!(e.to_string().contains("sigma"), "{e}");
        let bad = SensorConfig {
            depth: ChannelConfig {
                dropout_probability: 1.5,
                ..ChannelConfig::ideal()
            },
            ..SensorConfig::default()
        };
        assert!(
            bad.validate()
                .unwrap_err()
                .contains("sensors.depth.dropout_probability")
        );
    }
}
