//! A scenario's tank world behind the lockstep tank link.

use shoal_link::{Received, World};
use shoal_msgs::{SensorSample, VehicleId};
use shoal_scenario::runner::Run;

/// A scenario [`Run`] (built by [`Run::world`]: no agents of its own) as the tank link's
/// [`World`]: samples out, the agents' commands and control reports in, exactly as
/// [`Run::step`] passes them in-process.
pub struct ScenarioWorld {
    pub run: Run,
    ids: Vec<VehicleId>,
}

impl ScenarioWorld {
    pub fn new(run: Run) -> Self {
        let ids = run.lanes().map(|l| l.lane.id.clone()).collect();
        Self { run, ids }
    }

    /// The lanes' vehicle ids, in the order of samples and commands.
    pub fn ids(&self) -> &[VehicleId] {
        &self.ids
    }
}

impl World for ScenarioWorld {
    fn tick(&self) -> u64 {
        self.run.tick()
    }
    fn time_s(&self) -> f64 {
        self.run.time_s()
    }
    fn period_s(&self) -> f64 {
        self.run.period_s
    }
    fn is_done(&self) -> bool {
        self.run.is_done()
    }
    fn sense(&mut self) -> Vec<SensorSample> {
        self.run.sense()
    }
    fn actuate(&mut self, commands: Vec<Option<Received>>) -> Result<(), String> {
        let commands = commands
            .into_iter()
            .map(|c| c.map(|c| (c.command, c.report)))
            .collect();
        self.run.actuate(commands).map_err(|e| e.to_string())
    }
    fn actuate_timed(&mut self, commands: Vec<Vec<Received>>) -> Result<(), String> {
        let commands = (commands.into_iter())
            .map(|c| {
                (c.into_iter())
                    .map(|c| (c.after_s, (c.command, c.report)))
                    .collect()
            })
            .collect();
        self.run.actuate_timed(commands).map_err(|e| e.to_string())
    }
}
