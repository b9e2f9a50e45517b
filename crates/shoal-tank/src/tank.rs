//! The tank world: vehicles, actuators, the physics substep, contacts and events.

use std::collections::BTreeMap;
use std::sync::Mutex;

use nalgebra::{DVector, Matrix3, UnitQuaternion, Vector3, Vector6};
use rapier3d_f64::parry::query::intersection_test;
use rapier3d_f64::parry::shape::Cuboid;
use rapier3d_f64::prelude::{
    ActiveEvents, ColliderBuilder, ColliderHandle, ColliderSet, CollisionEvent as RapierCollision,
    ContactPair, EventHandler, MassProperties, PhysicsWorld, RigidBodyBuilder, RigidBodyHandle,
    RigidBodySet, SoftBodySet, SoftBodyTearEvent, Vector,
};
use serde::{Deserialize, Serialize};
use shoal_dynamics::{Actuator, Environment, GimbalLock, State, ThrusterSet, Vehicle, rk4_step};

use crate::config::{Coupling, TankConfig};
use crate::convert;
use crate::disturbance::{Disturbance, environment_at};
use crate::hull;
use crate::sensors::{SensorConfig, SensorSample, SensorSuite};

/// Why the tank refused something. Every variant names the field or the vehicle.
#[derive(Debug, thiserror::Error)]
pub enum TankError {
    #[error("tank config: `{field}` {message}")]
    Config { field: String, message: String },
    #[error("vehicle `{id}`: {message}")]
    Vehicle { id: String, message: String },
    #[error("vehicle `{id}` starts outside the tank: {message}")]
    OutsideTank { id: String, message: String },
    #[error("vehicle `{id}` starts overlapping vehicle `{other}`")]
    Overlap { id: String, other: String },
    #[error("vehicle `{id}` at t = {t_s} s: {source}")]
    GimbalLock {
        id: String,
        t_s: f64,
        #[source]
        source: GimbalLock,
    },
    #[error("vehicle `{id}`: the state became non-finite at t = {t_s} s")]
    Diverged { id: String, t_s: f64 },
    #[error("cannot step {dt_s} s: not a non-negative whole number of {substep_s} s substeps")]
    Step { dt_s: f64, substep_s: f64 },
}

/// Everything needed to put a vehicle in the tank.
#[derive(Debug, Clone)]
pub struct VehicleSpec {
    /// Unique id (ASCII letters, digits, `-`, `_`; not `wall` or `floor`).
    pub id: String,
    pub vehicle: Vehicle,
    pub actuator: Actuator,
    /// Initial η (NED) and ν (body).
    pub initial: State,
    pub sensors: SensorConfig,
    /// Seeds this vehicle's sensor noise (one stream per sensor channel).
    pub seed: u64,
    pub disturbances: Vec<Disturbance>,
}

impl VehicleSpec {
    /// A vehicle at rest at `eta` with thrusters, default sensors, seed 0 and no disturbances.
    pub fn new(id: impl Into<String>, vehicle: Vehicle, eta: Vector6<f64>) -> Self {
        Self {
            id: id.into(),
            vehicle,
            actuator: Actuator::Thrusters,
            initial: State::at_rest(eta),
            sensors: SensorConfig::default(),
            seed: 0,
            disturbances: Vec::new(),
        }
    }
}

/// A vehicle's place in the tank (insertion order, from 0), handed out by
/// [`Tank::add_vehicle`]. The methods that take one index the tank's vehicles directly: an
/// index from another tank with fewer vehicles panics.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct VehicleIndex(usize);

impl VehicleIndex {
    pub fn get(self) -> usize {
        self.0
    }
}

/// A contact that started: reported once per contact episode, on the first substep in which
/// the contact carried an impulse.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CollisionEvent {
    /// Sim time at the end of the substep that resolved the impact, s.
    pub t_s: f64,
    /// A vehicle id (for two vehicles, the one added first).
    pub a: String,
    /// `"wall"`, `"floor"` or another vehicle's id.
    pub b: String,
    /// Sum of the normal impulses at the contact points in that substep, N·s (> 0).
    pub impulse_n_s: f64,
}

/// Counters for profiling and for tests.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct TankStats {
    /// Substeps on which rapier's pipeline ran.
    pub physics_steps: u64,
    /// Substeps on which no hull was near anything and rapier was skipped.
    pub skipped_steps: u64,
}

const WALL: u128 = u128::MAX;
const FLOOR: u128 = u128::MAX - 1;

#[derive(Debug, Clone)]
enum ActuatorState {
    Thrusters {
        set: Box<ThrusterSet>,
        /// The wrench of one newton of each thruster, (d, r × d).
        columns: Vec<Vector6<f64>>,
        commanded: DVector<f64>,
        /// Thrust after motor lag (and failures), N.
        actual: DVector<f64>,
        next: DVector<f64>,
        /// Each thruster's motor-lag factor for one substep (`Thruster::lag_factor`).
        lag_factors: Vec<f64>,
    },
    Wrench {
        commanded: Vector6<f64>,
    },
}

#[derive(Debug)]
struct Slot {
    id: String,
    vehicle: Vehicle,
    actuator: ActuatorState,
    state: State,
    body: RigidBodyHandle,
    sensors: SensorSuite,
    disturbances: Vec<Disturbance>,
    dead: Vec<bool>,
    half: Vector3<f64>,
    /// Bounding-sphere radius of the hull, |half|.
    radius: f64,
    r_g: Vector3<f64>,
    inertia: Vector3<f64>,
    mass: f64,
    /// Wrench τ and environment of the last substep.
    tau: Vector6<f64>,
    env: Environment,
    /// Sim time of the last thrust or wrench command (the command watchdog's clock).
    last_command_s: Option<f64>,
    /// When the watchdog last zeroed the command, until the next command.
    watchdog_since_s: Option<f64>,
}

/// The command watchdog: a command older than `timeout_s` at `t_s` is replaced by zero thrust
/// (or a zero wrench) until the next command.
fn watchdog(slot: &mut Slot, timeout_s: f64, t_s: f64) {
    let Some(last) = slot.last_command_s else {
        return;
    };
    // A command set at t is still obeyed at t + timeout.
    if slot.watchdog_since_s.is_some() || t_s - last <= timeout_s + 1e-9 {
        return;
    }
    match &mut slot.actuator {
        ActuatorState::Thrusters { commanded, .. } => commanded.fill(0.0),
        ActuatorState::Wrench { commanded } => *commanded = Vector6::zeros(),
    }
    slot.watchdog_since_s = Some(t_s);
}

/// One substep's plan for one vehicle, computed before anything is committed. The tank keeps
/// one per vehicle and [`plan`] fills it in place (a `Plan` is ~400 bytes: moving it through a
/// return value and a `Vec::push` every substep was a measurable part of free motion).
#[derive(Debug, Clone, Copy, Default)]
struct Plan {
    tau: Vector6<f64>,
    env: Environment,
    /// Half the hull's vertical extent at the current attitude.
    vertical_extent: f64,
    /// RK4 target ([`Coupling::Rk4`]) or the current state ([`Coupling::RapierForces`]).
    target: State,
    /// ν̇ for [`Coupling::RapierForces`].
    accel: Vector6<f64>,
    /// Velocity handed to rapier (COM, world), [`Coupling::Rk4`].
    v_set: Vector3<f64>,
    w_set: Vector3<f64>,
}

/// Collects rapier's contact-force events of one step.
#[derive(Default)]
struct ForceEvents(Mutex<Vec<(ColliderHandle, ColliderHandle, f64)>>);

impl EventHandler for ForceEvents {
    fn handle_collision_event(
        &self,
        _bodies: &RigidBodySet,
        _colliders: &ColliderSet,
        _event: RapierCollision,
        _contact_pair: Option<&ContactPair>,
    ) {
    }

    fn handle_contact_force_event(
        &self,
        dt: f64,
        _bodies: &RigidBodySet,
        _colliders: &ColliderSet,
        pair: &ContactPair,
        total_force_magnitude: f64,
    ) {
        if let Ok(mut v) = self.0.lock() {
            v.push((pair.collider1, pair.collider2, total_force_magnitude * dt));
        }
    }

    fn handle_soft_body_tear_event(&self, _soft_bodies: &SoftBodySet, _event: &SoftBodyTearEvent) {}
}

/// The tank world. See the crate docs.
pub struct Tank {
    config: TankConfig,
    world: PhysicsWorld,
    slots: Vec<Slot>,
    tick: u64,
    collisions: Vec<CollisionEvent>,
    /// Contact episodes in progress, keyed by (entity, entity), with their colliders.
    episodes: BTreeMap<(u128, u128), (ColliderHandle, ColliderHandle)>,
    events: ForceEvents,
    plans: Vec<Plan>,
    affected: Vec<bool>,
    sweep: Vec<(Vector3<f64>, f64)>,
    stats: TankStats,
}

impl std::fmt::Debug for Tank {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Tank")
            .field("config", &self.config)
            .field(
                "vehicles",
                &self.slots.iter().map(|s| &s.id).collect::<Vec<_>>(),
            )
            .field("tick", &self.tick)
            .finish_non_exhaustive()
    }
}

impl Tank {
    pub fn new(config: TankConfig) -> Result<Self, TankError> {
        config.validate()?;
        let mut world = PhysicsWorld::new();
        world.gravity = Vector::ZERO;
        world.integration_parameters.dt = config.substep_s;
        let walls = world.insert_body(RigidBodyBuilder::fixed());
        let t = 1.0; // wall thickness
        let [lx, ly] = [config.size_m[0] / 2.0, config.size_m[1] / 2.0];
        let top = -config.wall_height_above_surface_m;
        let (zc, hz) = ((config.depth_m + top) / 2.0, (config.depth_m - top) / 2.0);
        let pieces = [
            // Floor, then the walls at x = ±L/2 and y = ±W/2 (inner faces).
            (
                FLOOR,
                Vector::new(lx + t, ly + t, t / 2.0),
                Vector::new(0.0, 0.0, config.depth_m + t / 2.0),
            ),
            (
                WALL,
                Vector::new(t / 2.0, ly + t, hz),
                Vector::new(lx + t / 2.0, 0.0, zc),
            ),
            (
                WALL,
                Vector::new(t / 2.0, ly + t, hz),
                Vector::new(-lx - t / 2.0, 0.0, zc),
            ),
            (
                WALL,
                Vector::new(lx + t, t / 2.0, hz),
                Vector::new(0.0, ly + t / 2.0, zc),
            ),
            (
                WALL,
                Vector::new(lx + t, t / 2.0, hz),
                Vector::new(0.0, -ly - t / 2.0, zc),
            ),
        ];
        for (tag, half, at) in pieces {
            world.insert_collider(
                ColliderBuilder::cuboid(half.x, half.y, half.z)
                    .translation(at)
                    .restitution(config.restitution)
                    .friction(config.friction)
                    .user_data(tag),
                Some(walls),
            );
        }
        Ok(Self {
            config,
            world,
            slots: Vec::new(),
            tick: 0,
            collisions: Vec::new(),
            episodes: BTreeMap::new(),
            events: ForceEvents::default(),
            plans: Vec::new(),
            affected: Vec::new(),
            sweep: Vec::new(),
            stats: TankStats::default(),
        })
    }

    pub fn config(&self) -> &TankConfig {
        &self.config
    }

    /// Adds a vehicle. Refuses a bad id, a start outside the tank or above the surface, a start
    /// overlapping another vehicle, non-finite numbers, bad sensor or disturbance settings, and
    /// a thruster actuator on a vehicle without thrusters.
    pub fn add_vehicle(&mut self, spec: VehicleSpec) -> Result<VehicleIndex, TankError> {
        let id = spec.id.clone();
        let bad = |message: String| TankError::Vehicle {
            id: id.clone(),
            message,
        };
        if id.is_empty()
            || !id
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
            || id == "wall"
            || id == "floor"
        {
            return Err(bad(
                "an id is non-empty ASCII letters, digits, '-' or '_', and not `wall` or `floor`"
                    .into(),
            ));
        }
        if self.slots.iter().any(|s| s.id == id) {
            return Err(bad("another vehicle already has this id".into()));
        }
        if !spec.initial.is_finite() {
            return Err(bad(format!(
                "initial state is not finite: {:?}",
                spec.initial
            )));
        }
        spec.vehicle
            .params
            .validate(&format!("vehicle `{id}` parameters"))
            .map_err(|e| bad(e.to_string()))?;
        shoal_dynamics::Kinematics::new(&spec.initial.eta).map_err(|source| {
            TankError::GimbalLock {
                id: id.clone(),
                t_s: self.time_s(),
                source,
            }
        })?;
        spec.sensors.validate().map_err(&bad)?;
        let thrusters = match spec.actuator {
            Actuator::Thrusters => {
                if spec.vehicle.params.thrusters.is_empty() {
                    return Err(bad(
                        "has no thrusters: use `Actuator::IdealWrench` or give it thrusters".into(),
                    ));
                }
                spec.vehicle.params.thrusters.len()
            }
            Actuator::IdealWrench => 0,
        };
        for (k, d) in spec.disturbances.iter().enumerate() {
            d.validate(thrusters)
                .map_err(|m| bad(format!("disturbances[{k}]: {m}")))?;
        }

        // Geometry: inside the tank, below the surface, clear of the others.
        let half = Vector3::from(spec.vehicle.params.hull.size_m) / 2.0;
        let eta = spec.initial.eta;
        let r = shoal_dynamics::kinematics::rotation(eta[3], eta[4], eta[5]);
        let ext = hull::aabb_half_extents(&r, &half);
        let p = Vector3::new(eta[0], eta[1], eta[2]);
        let [lx, ly] = [self.config.size_m[0] / 2.0, self.config.size_m[1] / 2.0];
        let outside = |message: String| TankError::OutsideTank {
            id: id.clone(),
            message,
        };
        if p.x.abs() + ext.x > lx || p.y.abs() + ext.y > ly {
            return Err(outside(format!(
                "hull spans x ∈ [{:.3}, {:.3}], y ∈ [{:.3}, {:.3}] m; the walls are at x = ±{lx}, y = ±{ly} m",
                p.x - ext.x,
                p.x + ext.x,
                p.y - ext.y,
                p.y + ext.y
            )));
        }
        if p.z + ext.z > self.config.depth_m {
            return Err(outside(format!(
                "hull bottom at z = {:.3} m is below the floor (z = {} m)",
                p.z + ext.z,
                self.config.depth_m
            )));
        }
        if p.z < 0.0 {
            return Err(outside(format!(
                "body origin at z = {} m is above the surface (z = 0)",
                p.z
            )));
        }
        let pose = convert::pose_from_eta(&eta);
        let cuboid = Cuboid::new(convert::to_glam(&half));
        for other in &self.slots {
            let other_pose = convert::pose_from_eta(&other.state.eta);
            let other_box = Cuboid::new(convert::to_glam(&other.half));
            let hit = intersection_test(&pose, &cuboid, &other_pose, &other_box)
                .map(|i| i.intersecting)
                .unwrap_or(true);
            if hit {
                return Err(TankError::Overlap {
                    id,
                    other: other.id.clone(),
                });
            }
        }

        // The rapier body: body frame = Fossen body frame, origin at CO, centre of mass at r_g,
        // the rigid mass and principal inertia about the CG (no added mass: see the crate docs).
        let index = self.slots.len();
        let rb = &spec.vehicle.params.rigid_body;
        let r_g = spec.vehicle.r_g_m;
        let inertia = Vector3::from(rb.inertia_kg_m2);
        let (v_c, w) = convert::world_velocity(&r, &spec.initial.nu, &r_g);
        let body = self.world.insert_body(
            RigidBodyBuilder::dynamic()
                .pose(pose)
                .linvel(convert::to_glam(&v_c))
                .angvel(convert::to_glam(&w))
                .gravity_scale(0.0)
                .gyroscopic_forces_enabled(false)
                .can_sleep(false),
        );
        self.world.insert_collider(
            ColliderBuilder::cuboid(half.x, half.y, half.z)
                .mass_properties(MassProperties::new(
                    convert::to_glam(&r_g),
                    rb.mass_kg,
                    convert::to_glam(&inertia),
                ))
                .restitution(self.config.restitution)
                .friction(self.config.friction)
                .active_events(ActiveEvents::CONTACT_FORCE_EVENTS)
                .contact_force_event_threshold(0.0)
                .user_data(index as u128),
            Some(body),
        );
        let actuator = match spec.actuator {
            Actuator::Thrusters => {
                let set = ThrusterSet::from_params(&spec.vehicle.params.thrusters);
                let n = set.len();
                ActuatorState::Thrusters {
                    columns: set.thrusters.iter().map(|t| t.wrench_column()).collect(),
                    lag_factors: set.lag_factors(self.config.substep_s),
                    set: Box::new(set),
                    commanded: DVector::zeros(n),
                    actual: DVector::zeros(n),
                    next: DVector::zeros(n),
                }
            }
            Actuator::IdealWrench => ActuatorState::Wrench {
                commanded: Vector6::zeros(),
            },
        };
        self.slots.push(Slot {
            sensors: SensorSuite::new(&spec.sensors, self.config.substep_s, spec.seed),
            mass: rb.mass_kg,
            id: spec.id,
            vehicle: spec.vehicle,
            actuator,
            state: spec.initial,
            body,
            disturbances: spec.disturbances,
            dead: vec![false; thrusters],
            half,
            radius: half.norm(),
            r_g,
            inertia,
            tau: Vector6::zeros(),
            env: Environment::default(),
            last_command_s: None,
            watchdog_since_s: None,
        });
        Ok(VehicleIndex(index))
    }

    /// Adds a disturbance to a vehicle (validated as in [`Tank::add_vehicle`]).
    pub fn add_disturbance(
        &mut self,
        idx: VehicleIndex,
        disturbance: Disturbance,
    ) -> Result<(), TankError> {
        let slot = &mut self.slots[idx.0];
        disturbance
            .validate(slot.dead.len())
            .map_err(|message| TankError::Vehicle {
                id: slot.id.clone(),
                message: format!("disturbance: {message}"),
            })?;
        slot.disturbances.push(disturbance);
        Ok(())
    }

    /// Commands each thruster, N (positive along its direction). Held until the next command;
    /// saturated to the thruster's limits and lagged by its motor time constant.
    pub fn set_thrust(&mut self, idx: VehicleIndex, thrust_n: &[f64]) -> Result<(), TankError> {
        let now = self.time_s();
        let slot = &mut self.slots[idx.0];
        let id = &slot.id;
        match &mut slot.actuator {
            ActuatorState::Thrusters { commanded, .. } => {
                if thrust_n.len() != commanded.len() {
                    return Err(TankError::Vehicle {
                        id: id.clone(),
                        message: format!(
                            "{} thrust command(s) for {} thrusters",
                            thrust_n.len(),
                            commanded.len()
                        ),
                    });
                }
                if let Some(k) = thrust_n.iter().position(|x| !x.is_finite()) {
                    return Err(TankError::Vehicle {
                        id: id.clone(),
                        message: format!("thrust command [{k}] is {}", thrust_n[k]),
                    });
                }
                commanded.copy_from_slice(thrust_n);
                slot.last_command_s = Some(now);
                slot.watchdog_since_s = None;
                Ok(())
            }
            ActuatorState::Wrench { .. } => Err(TankError::Vehicle {
                id: id.clone(),
                message: "has an ideal wrench actuator: use `set_wrench`".into(),
            }),
        }
    }

    /// Commands the body wrench τ of an [`Actuator::IdealWrench`] vehicle.
    pub fn set_wrench(&mut self, idx: VehicleIndex, tau: Vector6<f64>) -> Result<(), TankError> {
        let now = self.time_s();
        let slot = &mut self.slots[idx.0];
        match &mut slot.actuator {
            ActuatorState::Wrench { commanded } => {
                if !tau.iter().all(|x| x.is_finite()) {
                    return Err(TankError::Vehicle {
                        id: slot.id.clone(),
                        message: format!("wrench command is not finite: {tau:?}"),
                    });
                }
                *commanded = tau;
                slot.last_command_s = Some(now);
                slot.watchdog_since_s = None;
                Ok(())
            }
            ActuatorState::Thrusters { .. } => Err(TankError::Vehicle {
                id: slot.id.clone(),
                message: "has thrusters: send thrust commands with `set_thrust` \
                          (`ThrusterSet::allocate` turns a wrench into them)"
                    .into(),
            }),
        }
    }

    /// Advances by `dt_s`, which must be a whole number of substeps; returns how many. If a
    /// substep fails, the substeps before it stay applied and that one is not.
    pub fn step(&mut self, dt_s: f64) -> Result<u64, TankError> {
        let h = self.config.substep_s;
        let n = (dt_s / h).round();
        if !dt_s.is_finite() || dt_s < 0.0 || (n * h - dt_s).abs() > 1e-6 * h {
            return Err(TankError::Step { dt_s, substep_s: h });
        }
        let n = n as u64;
        self.step_substeps(n)?;
        Ok(n)
    }

    /// Advances by `n` substeps.
    pub fn step_substeps(&mut self, n: u64) -> Result<(), TankError> {
        for _ in 0..n {
            self.substep()?;
        }
        Ok(())
    }

    /// Substeps since the start.
    pub fn ticks(&self) -> u64 {
        self.tick
    }

    /// Sim time, s (ticks × substep).
    pub fn time_s(&self) -> f64 {
        self.tick as f64 * self.config.substep_s
    }

    pub fn vehicle_count(&self) -> usize {
        self.slots.len()
    }

    /// Indices in insertion order.
    pub fn indices(&self) -> impl Iterator<Item = VehicleIndex> + use<> {
        (0..self.slots.len()).map(VehicleIndex)
    }

    pub fn index_of(&self, id: &str) -> Option<VehicleIndex> {
        self.slots.iter().position(|s| s.id == id).map(VehicleIndex)
    }

    pub fn vehicle_id(&self, idx: VehicleIndex) -> &str {
        &self.slots[idx.0].id
    }

    pub fn vehicle(&self, idx: VehicleIndex) -> &Vehicle {
        &self.slots[idx.0].vehicle
    }

    /// The true state: η in NED (φ and ψ continuous, not wrapped), ν in the body frame.
    /// For metrics and tests; controllers see [`Tank::sense`].
    pub fn true_state(&self, idx: VehicleIndex) -> State {
        self.slots[idx.0].state
    }

    /// Thrust each thruster gave over the last substep (after lag, limits and failures), N.
    /// Empty for an ideal-wrench vehicle.
    pub fn applied_thrust(&self, idx: VehicleIndex) -> &[f64] {
        match &self.slots[idx.0].actuator {
            ActuatorState::Thrusters { actual, .. } => actual.as_slice(),
            ActuatorState::Wrench { .. } => &[],
        }
    }

    /// The actuator wrench τ of the last substep (body frame).
    pub fn applied_wrench(&self, idx: VehicleIndex) -> Vector6<f64> {
        self.slots[idx.0].tau
    }

    /// The environment (disturbances, current, buoyancy fraction) of the last substep.
    pub fn environment(&self, idx: VehicleIndex) -> Environment {
        self.slots[idx.0].env
    }

    /// Polls the vehicle's sensors now, stamped with the caller's lockstep tick `tick` and
    /// fleet time `t_s` (k·T of the control period, which the tank's substep count only
    /// approximates): `None` when no channel has a new reading (see [`crate::sensors`]).
    pub fn sense(&mut self, idx: VehicleIndex, tick: u64, t_s: f64) -> Option<SensorSample> {
        let substep = self.tick;
        let slot = &mut self.slots[idx.0];
        let s = slot.sensors.sample(substep, tick, t_s, &slot.state);
        (!s.is_empty()).then_some(s)
    }

    /// Since when the command watchdog holds the vehicle at zero thrust (no command for
    /// `command_timeout_s`); `None` while its commands are fresh.
    pub fn watchdog_since_s(&self, idx: VehicleIndex) -> Option<f64> {
        self.slots[idx.0].watchdog_since_s
    }

    /// Contact starts since the last call, in time order.
    pub fn drain_collisions(&mut self) -> Vec<CollisionEvent> {
        std::mem::take(&mut self.collisions)
    }

    pub fn stats(&self) -> TankStats {
        self.stats
    }

    // ---------------------------------------------------------------------------------------

    fn substep(&mut self) -> Result<(), TankError> {
        let t = self.time_s();
        let mut plans = std::mem::take(&mut self.plans);
        plans.resize_with(self.slots.len(), Plan::default);
        let mut result = Ok(());
        for (slot, p) in self.slots.iter_mut().zip(plans.iter_mut()) {
            watchdog(slot, self.config.command_timeout_s, t);
            if let Err(e) = plan(slot, &self.config, t, p) {
                result = Err(e);
                break;
            }
        }
        if result.is_ok() {
            // Commit the actuators: `plan` left the lagged thrusts in `next`.
            for (slot, plan) in self.slots.iter_mut().zip(&plans) {
                slot.tau = plan.tau;
                slot.env = plan.env;
                if let ActuatorState::Thrusters { actual, next, .. } = &mut slot.actuator {
                    std::mem::swap(actual, next);
                }
            }
            result = match self.config.coupling {
                Coupling::Rk4 => self.substep_rk4(&mut plans),
                Coupling::RapierForces => self.substep_forces(&plans),
            };
        }
        self.plans = plans;
        result?;
        self.tick += 1;
        Ok(())
    }

    fn substep_rk4(&mut self, plans: &mut [Plan]) -> Result<(), TankError> {
        let h = self.config.substep_s;
        if self.config.skip_idle_physics && !self.anything_near(plans) {
            for (slot, plan) in self.slots.iter_mut().zip(plans.iter()) {
                slot.state = plan.target;
            }
            // Nothing touches: every contact episode has ended.
            self.episodes.clear();
            self.stats.skipped_steps += 1;
            return Ok(());
        }
        // Hand rapier the current poses and the velocities that carry each body to its RK4
        // target: the COM displacement and the rotation vector of R' Rᵀ, over h.
        for (slot, plan) in self.slots.iter().zip(plans.iter_mut()) {
            let (q0, q1) = (
                convert::unit_quaternion(&slot.state.eta),
                convert::unit_quaternion(&plan.target.eta),
            );
            let com = |eta: &Vector6<f64>, q: &UnitQuaternion<f64>| {
                Vector3::new(eta[0], eta[1], eta[2]) + q * slot.r_g
            };
            plan.v_set = (com(&plan.target.eta, &q1) - com(&slot.state.eta, &q0)) / h;
            plan.w_set = (q1 * q0.inverse()).scaled_axis() / h;
            let body = &mut self.world.bodies[slot.body];
            body.set_position(convert::pose_from_eta(&slot.state.eta), true);
            body.set_linvel(convert::to_glam(&plan.v_set), true);
            body.set_angvel(convert::to_glam(&plan.w_set), true);
        }
        self.physics_step()?;
        for (i, (slot, plan)) in self.slots.iter_mut().zip(plans.iter()).enumerate() {
            if !self.affected[i] {
                // No contact touched it: rapier moved it along the velocity we gave (with its
                // own first-order rotation update); the RK4 state is the exact one.
                slot.state = plan.target;
                continue;
            }
            // A contact changed rapier's velocity by (Δv, Δω): add that change to the RK4
            // target's world velocity, and take rapier's pose (contacts moved it).
            let body = &self.world.bodies[slot.body];
            let dv = convert::from_glam(body.linvel()) - plan.v_set;
            let dw = convert::from_glam(body.angvel()) - plan.w_set;
            let r_t = convert::unit_quaternion(&plan.target.eta).to_rotation_matrix();
            let (v_t, w_t) = convert::world_velocity(r_t.matrix(), &plan.target.nu, &slot.r_g);
            let pose = *body.position();
            let r_f: Matrix3<f64> = convert::quat_from_glam(&pose.rotation)
                .to_rotation_matrix()
                .into_inner();
            let state = State {
                eta: convert::eta_from_pose(&pose, &plan.target.eta),
                nu: convert::body_velocity(&r_f, &(v_t + dv), &(w_t + dw), &slot.r_g),
            };
            if !state.is_finite() {
                return Err(TankError::Diverged {
                    id: slot.id.clone(),
                    t_s: self.tick as f64 * h,
                });
            }
            slot.state = state;
        }
        Ok(())
    }

    fn substep_forces(&mut self, plans: &[Plan]) -> Result<(), TankError> {
        // The force and torque that give the Fossen acceleration with the rigid mass and inertia.
        // ν̇ is the derivative of body-frame components about CO, so the COM acceleration in the
        // body frame is a_c = ν̇₁ + ν₂ × ν₁ + ν̇₂ × r_g + ν₂ × (ν₂ × r_g), and ω̇_world = R ν̇₂.
        for (slot, plan) in self.slots.iter().zip(plans) {
            let s = &slot.state;
            let r = convert::unit_quaternion(&s.eta).to_rotation_matrix();
            let v = Vector3::new(s.nu[0], s.nu[1], s.nu[2]);
            let w = Vector3::new(s.nu[3], s.nu[4], s.nu[5]);
            let a = &plan.accel;
            let dv = Vector3::new(a[0], a[1], a[2]);
            let dw = Vector3::new(a[3], a[4], a[5]);
            let a_c = dv + w.cross(&v) + dw.cross(&slot.r_g) + w.cross(&w.cross(&slot.r_g));
            let force = r * (a_c * slot.mass);
            let torque = r * slot.inertia.component_mul(&dw);
            let body = &mut self.world.bodies[slot.body];
            body.reset_forces(true);
            body.reset_torques(true);
            body.add_force(convert::to_glam(&force), true);
            body.add_torque(convert::to_glam(&torque), true);
        }
        self.physics_step()?;
        let h = self.config.substep_s;
        for slot in &mut self.slots {
            let body = &self.world.bodies[slot.body];
            let pose = *body.position();
            let r: Matrix3<f64> = convert::quat_from_glam(&pose.rotation)
                .to_rotation_matrix()
                .into_inner();
            let state = State {
                eta: convert::eta_from_pose(&pose, &slot.state.eta),
                nu: convert::body_velocity(
                    &r,
                    &convert::from_glam(body.linvel()),
                    &convert::from_glam(body.angvel()),
                    &slot.r_g,
                ),
            };
            if !state.is_finite() {
                return Err(TankError::Diverged {
                    id: slot.id.clone(),
                    t_s: self.tick as f64 * h,
                });
            }
            slot.state = state;
        }
        Ok(())
    }

    /// Runs rapier's pipeline once, records contact starts and which vehicles a contact touched.
    fn physics_step(&mut self) -> Result<(), TankError> {
        self.stats.physics_steps += 1;
        if let Ok(mut v) = self.events.0.lock() {
            v.clear();
        }
        self.world.step_with_events(&(), &self.events);
        let t_end = (self.tick + 1) as f64 * self.config.substep_s;
        self.affected.clear();
        self.affected.resize(self.slots.len(), false);
        let mut impulses: BTreeMap<(u128, u128), (ColliderHandle, ColliderHandle, f64)> =
            BTreeMap::new();
        let events = self
            .events
            .0
            .lock()
            .map(|mut v| std::mem::take(&mut *v))
            .unwrap_or_default();
        for (c1, c2, impulse) in events {
            let (Some(a), Some(b)) = (
                self.world.colliders.get(c1).map(|c| c.user_data),
                self.world.colliders.get(c2).map(|c| c.user_data),
            ) else {
                continue;
            };
            for e in [a, b] {
                if let Some(x) = self.affected.get_mut(e as usize) {
                    *x = true;
                }
            }
            let key = if a <= b { (a, b) } else { (b, a) };
            let cols = if a <= b { (c1, c2) } else { (c2, c1) };
            impulses.entry(key).or_insert((cols.0, cols.1, 0.0)).2 += impulse;
        }
        // Episodes end when the pair has no contact left (rapier keeps speculative contacts
        // within its prediction distance, which gives some hysteresis).
        let world = &self.world;
        self.episodes.retain(|key, (c1, c2)| {
            impulses.contains_key(key)
                || world
                    .narrow_phase
                    .contact_pair(*c1, *c2)
                    .is_some_and(|p| p.has_any_active_contact())
        });
        for (key, (c1, c2, impulse)) in impulses {
            if impulse > 0.0 && !self.episodes.contains_key(&key) {
                self.episodes.insert(key, (c1, c2));
                let name = |e: u128| match e {
                    WALL => "wall".to_owned(),
                    FLOOR => "floor".to_owned(),
                    i => self.slots[i as usize].id.clone(),
                };
                self.collisions.push(CollisionEvent {
                    t_s: t_end,
                    a: name(key.0),
                    b: name(key.1),
                    impulse_n_s: impulse,
                });
            }
        }
        Ok(())
    }

    /// Could any hull reach a wall, the floor or another hull during this substep? A
    /// conservative test on bounding spheres (walls, other hulls) and the exact vertical extent
    /// (floor), inflated by each body's displacement over the substep and twice rapier's
    /// prediction distance; pairs by sort-and-sweep along x.
    fn anything_near(&mut self, plans: &[Plan]) -> bool {
        let slack = 2.0 * self.world.integration_parameters.prediction_distance() + 0.01;
        let [lx, ly] = [self.config.size_m[0] / 2.0, self.config.size_m[1] / 2.0];
        let depth = self.config.depth_m;
        let pos = |eta: &Vector6<f64>| Vector3::new(eta[0], eta[1], eta[2]);
        let mut sweep = std::mem::take(&mut self.sweep);
        sweep.clear();
        let mut max_reach = 0.0f64;
        let mut near = false;
        for (slot, plan) in self.slots.iter().zip(plans) {
            let p = pos(&slot.state.eta);
            let d = (pos(&plan.target.eta) - p).norm();
            let turn = (plan.target.eta.fixed_rows::<3>(3) - slot.state.eta.fixed_rows::<3>(3))
                .abs()
                .sum();
            let reach = slot.radius + d;
            if p.x.abs() + reach + slack >= lx
                || p.y.abs() + reach + slack >= ly
                || p.z + plan.vertical_extent + slot.radius * turn + d + slack >= depth
            {
                near = true;
                break;
            }
            max_reach = max_reach.max(reach);
            sweep.push((p, reach));
        }
        if !near {
            sweep.sort_unstable_by(|a, b| a.0.x.total_cmp(&b.0.x));
            'pairs: for (i, (pa, ra)) in sweep.iter().enumerate() {
                for (pb, rb) in &sweep[i + 1..] {
                    if pb.x - pa.x > ra + max_reach + slack {
                        break;
                    }
                    let reach = ra + rb + slack;
                    if (pa - pb).norm_squared() < reach * reach {
                        near = true;
                        break 'pairs;
                    }
                }
            }
        }
        self.sweep = sweep;
        near
    }
}

/// One vehicle's substep before anything is committed, into `plan`: disturbances and buoyancy
/// fraction at `t_s`, the actuator wrench (thrusters lagged into `next`, which the caller
/// commits), and the RK4 target or the Fossen acceleration.
fn plan(slot: &mut Slot, config: &TankConfig, t_s: f64, plan: &mut Plan) -> Result<(), TankError> {
    let h = config.substep_s;
    let s = slot.state;
    plan.env = environment_at(&slot.disturbances, t_s, &mut slot.dead);
    let row = hull::down_row(&s.eta);
    plan.vertical_extent = hull::vertical_half_extent(&row, &slot.half);
    plan.env.buoyancy_fraction = hull::submerged_fraction(s.eta[2], plan.vertical_extent);
    plan.tau = match &mut slot.actuator {
        ActuatorState::Thrusters {
            set,
            columns,
            commanded,
            actual,
            next,
            lag_factors,
        } => {
            next.copy_from(actual);
            set.lag_with_factors(next, commanded, lag_factors);
            let mut tau = Vector6::zeros();
            for (j, (t, col)) in set.thrusters.iter().zip(columns.iter()).enumerate() {
                if slot.dead[j] {
                    next[j] = 0.0;
                }
                // A thruster out of the water pushes nothing.
                if s.eta[2] + row.dot(&t.position_m) >= 0.0 {
                    tau += col * next[j];
                }
            }
            tau
        }
        ActuatorState::Wrench { commanded } => *commanded * plan.env.buoyancy_fraction,
    };
    let gimbal = |source| TankError::GimbalLock {
        id: slot.id.clone(),
        t_s,
        source,
    };
    plan.target = s;
    plan.accel = Vector6::zeros();
    plan.v_set = Vector3::zeros();
    plan.w_set = Vector3::zeros();
    let finite = match config.coupling {
        Coupling::Rk4 => {
            plan.target = rk4_step(&slot.vehicle, &s, &plan.tau, &plan.env, h).map_err(gimbal)?;
            plan.target.is_finite()
        }
        Coupling::RapierForces => {
            plan.accel = slot
                .vehicle
                .acceleration(&s.eta, &s.nu, &plan.tau, &plan.env)
                .map_err(gimbal)?;
            plan.accel.iter().all(|x| x.is_finite())
        }
    };
    if !finite {
        return Err(TankError::Diverged {
            id: slot.id.clone(),
            t_s,
        });
    }
    Ok(())
}
