//! The paper's published results (real vehicle, LIRMIA III), for the report and the tests.

use crate::spec::{Axis, Controller, PaperExperiment};

/// One RMSE the paper reports: experiment, table, axis, controller, value in report units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PaperRmse {
    pub experiment: PaperExperiment,
    pub table: &'static str,
    pub axis: Axis,
    pub controller: Controller,
    pub rmse: f64,
}

const fn row(
    experiment: PaperExperiment,
    table: &'static str,
    axis: Axis,
    controller: Controller,
    rmse: f64,
) -> PaperRmse {
    PaperRmse {
        experiment,
        table,
        axis,
        controller,
        rmse,
    }
}

use Controller::{Bbsc, Gsta};
use PaperExperiment::{BuoyancyFloats, DampingPlate, DepthSine, YawSine};

/// Tables 3, 4 and 5 (RMSE; degrees for yaw, metres for depth).
pub const PAPER_RMSE: &[PaperRmse] = &[
    row(YawSine, "Table 3", Axis::Yaw, Gsta, 2.9294),
    row(YawSine, "Table 3", Axis::Yaw, Bbsc, 6.2846),
    row(DepthSine, "Table 3", Axis::Z, Gsta, 0.6479),
    row(DepthSine, "Table 3", Axis::Z, Bbsc, 0.7890),
    row(DampingPlate, "Table 4", Axis::Yaw, Gsta, 9.7041),
    row(DampingPlate, "Table 4", Axis::Yaw, Bbsc, 8.1504),
    row(DampingPlate, "Table 4", Axis::Z, Gsta, 0.0548),
    row(DampingPlate, "Table 4", Axis::Z, Bbsc, 0.1442),
    row(BuoyancyFloats, "Table 5", Axis::Yaw, Gsta, 6.6338),
    row(BuoyancyFloats, "Table 5", Axis::Yaw, Bbsc, 9.2645),
    row(BuoyancyFloats, "Table 5", Axis::Z, Gsta, 0.5744),
    row(BuoyancyFloats, "Table 5", Axis::Z, Bbsc, 0.2263),
];

/// The paper's RMSE for one experiment, axis and controller, if it gives one.
pub fn paper_rmse(experiment: PaperExperiment, axis: Axis, controller: Controller) -> Option<f64> {
    PAPER_RMSE
        .iter()
        .find(|r| r.experiment == experiment && r.axis == axis && r.controller == controller)
        .map(|r| r.rmse)
}

/// The axes with a paper RMSE for `experiment`, in table order (yaw, then depth).
pub fn paper_axes(experiment: PaperExperiment) -> Vec<Axis> {
    let mut axes: Vec<Axis> = Vec::new();
    for r in PAPER_RMSE.iter().filter(|r| r.experiment == experiment) {
        if !axes.contains(&r.axis) {
            axes.push(r.axis);
        }
    }
    axes
}

pub fn table_of(experiment: PaperExperiment) -> Option<&'static str> {
    PAPER_RMSE
        .iter()
        .find(|r| r.experiment == experiment)
        .map(|r| r.table)
}
