//! The plant alone under a thrust table: the open-loop reference that pins the plant's
//! dynamics and its sensor stream without the controller in the way.

use std::path::Path;

use delphin2_plant::{Plant, PlantOutputs};
use serde::{Deserialize, Serialize};

use crate::closed_loop::{InProcessPlant, PlantUnit, SimError};
use crate::scenario::Scenario;
use crate::Error;

/// One row of a thrust table: from `t` on, until the next row, the plant is given these
/// thrusts.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[allow(non_snake_case)]
pub struct ThrustPoint {
    pub t: f64,
    pub T_vf: f64,
    pub T_vr: f64,
}

/// One row of `plant.csv`: the thrusts applied over the step from `t` and the plant's outputs
/// at `t`. Two structs side by side rather than one inside the other: csv writes the header
/// of a tuple from its structs' field names (`t,T_vf,T_vr,z,w,…`) but refuses a nested one.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PlantRow(pub ThrustPoint, pub PlantOutputs);

/// Reads a thrust table (CSV with the columns `t, T_vf, T_vr`, times strictly increasing and
/// the first at 0).
pub fn read_thrust_table(path: &Path) -> Result<Vec<ThrustPoint>, Error> {
    let bad = |why: String| Error::Argument(format!("{}: {why}", path.display()));
    let mut reader = csv::Reader::from_path(path).map_err(|e| bad(e.to_string()))?;
    let mut table: Vec<ThrustPoint> = Vec::new();
    for (i, row) in reader.deserialize().enumerate() {
        let p: ThrustPoint = row.map_err(|e| bad(format!("row {}: {e}", i + 1)))?;
        if !(p.t.is_finite() && p.T_vf.is_finite() && p.T_vr.is_finite()) {
            return Err(bad(format!("row {}: every value must be finite", i + 1)));
        }
        if table.last().is_some_and(|last| p.t <= last.t) {
            return Err(bad(format!("row {}: t = {} does not increase", i + 1, p.t)));
        }
        table.push(p);
    }
    match table.first() {
        None => Err(bad("the table is empty".into())),
        Some(first) if first.t != 0.0 => Err(bad(format!("the first row is at t = {}, not 0", first.t))),
        Some(_) => Ok(table),
    }
}

/// The thrusts of `table` at `t` (the last row at or before it).
fn thrust_at(table: &[ThrustPoint], t: f64) -> [f64; 2] {
    // A row's time counts as reached within 1e-9 s, so a table written with round times
    // matches the samples at k·dt (3·0.1 is 0.30000000000000004 in binary).
    let i = table.partition_point(|p| p.t <= t + 1e-9);
    let p = table[i.saturating_sub(1)];
    [p.T_vf, p.T_vr]
}

/// Steps the plant of `s` from 0 to `s.run.duration` in steps of the controller's `dt`,
/// giving it the thrusts of `table`; one row per sample, the last read after the last step.
pub(crate) fn drive(s: &Scenario, plant: &mut dyn PlantUnit, table: &[ThrustPoint]) -> Result<Vec<PlantRow>, SimError> {
    let dt = s.controller.dt;
    let n = s.samples();
    let mut rows = Vec::with_capacity(n + 1);
    for k in 0..=n {
        let t = k as f64 * dt;
        let err = |e: crate::closed_loop::UnitError| SimError { unit: "plant", t, message: e.to_string() };
        let u = thrust_at(table, t);
        let o = plant.outputs().map_err(err)?;
        rows.push(PlantRow(ThrustPoint { t, T_vf: u[0], T_vr: u[1] }, o));
        if k == n {
            break;
        }
        plant.set_input(u).map_err(err)?;
        plant.do_step(t, dt).map_err(err)?;
    }
    Ok(rows)
}

/// The open-loop run in process.
pub fn drive_in_process(s: &Scenario, table: &[ThrustPoint]) -> Result<Vec<PlantRow>, Error> {
    s.validate()?;
    let mut plant = InProcessPlant(Plant::new(s.plant.clone()).map_err(crate::ScenarioError::from)?);
    Ok(drive(s, &mut plant, table)?)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thrust_is_held_from_each_row_to_the_next() {
        let table = [ThrustPoint { t: 0.0, T_vf: 1.0, T_vr: 2.0 }, ThrustPoint { t: 0.3, T_vf: 3.0, T_vr: 4.0 }];
        assert_eq!(thrust_at(&table, 0.0), [1.0, 2.0]);
        assert_eq!(thrust_at(&table, 0.2), [1.0, 2.0]);
        // 3 × 0.1 is 0.30000000000000004 in binary; it still reaches the 0.3 row.
        assert_eq!(thrust_at(&table, 3.0 * 0.1), [3.0, 4.0]);
        assert_eq!(thrust_at(&table, 0.1 * 3.0 - 1e-12), [3.0, 4.0]);
        assert_eq!(thrust_at(&table, 99.0), [3.0, 4.0]);
    }
}
