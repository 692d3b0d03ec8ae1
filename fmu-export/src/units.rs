//! SI units and declared types shared by models.

use crate::{Quantity, Unit};

const fn unit(name: &'static str, kg: i32, m: i32, s: i32, rad: i32) -> Unit {
    Unit { name, kg, m, s, rad, display: None }
}

pub const M: Unit = unit("m", 0, 1, 0, 0);
pub const M_PER_S: Unit = unit("m/s", 0, 1, -1, 0);
pub const RAD: Unit = Unit { display: Some(("deg", 180.0 / std::f64::consts::PI)), ..unit("rad", 0, 0, 0, 1) };
pub const RAD_PER_S: Unit =
    Unit { display: Some(("deg/s", 180.0 / std::f64::consts::PI)), ..unit("rad/s", 0, 0, -1, 1) };
pub const N: Unit = unit("N", 1, 1, -2, 0);
pub const N2: Unit = unit("N2", 2, 2, -4, 0);
pub const KG: Unit = unit("kg", 1, 0, 0, 0);
pub const KG_M2: Unit = unit("kg.m2", 1, 2, 0, 0);
pub const KG_PER_M3: Unit = unit("kg/m3", 1, -3, 0, 0);
pub const M3: Unit = unit("m3", 0, 3, 0, 0);
pub const S: Unit = unit("s", 0, 0, 1, 0);
pub const N_S_PER_M: Unit = unit("N.s/m", 1, 0, -1, 0);
pub const N_M_S_PER_RAD: Unit = unit("N.m.s/rad", 1, 2, -1, -1);
pub const ONE: Unit = unit("1", 0, 0, 0, 0);

const fn q(type_name: &'static str, quantity: &'static str, unit: Unit, display: bool) -> Quantity {
    Quantity { type_name, quantity, unit, display }
}

pub static DEPTH: Quantity = q("Depth", "Length", M, false);
pub static LENGTH: Quantity = q("Length", "Length", M, false);
pub static VELOCITY: Quantity = q("Velocity", "Velocity", M_PER_S, false);
pub static ANGLE: Quantity = q("Angle", "Angle", RAD, true);
pub static ANGULAR_VELOCITY: Quantity = q("AngularVelocity", "AngularVelocity", RAD_PER_S, true);
pub static FORCE: Quantity = q("Force", "Force", N, false);
pub static FORCE_VARIANCE: Quantity = q("ForceVariance", "ForceVariance", N2, false);
pub static MASS: Quantity = q("Mass", "Mass", KG, false);
pub static INERTIA: Quantity = q("MomentOfInertia", "MomentOfInertia", KG_M2, false);
pub static DENSITY: Quantity = q("Density", "Density", KG_PER_M3, false);
pub static VOLUME: Quantity = q("Volume", "Volume", M3, false);
pub static TIME: Quantity = q("Time", "Time", S, false);
pub static LINEAR_DAMPING: Quantity =
    q("TranslationalDampingConstant", "TranslationalDampingConstant", N_S_PER_M, false);
pub static ANGULAR_DAMPING: Quantity =
    q("RotationalDampingConstant", "RotationalDampingConstant", N_M_S_PER_RAD, false);
pub static DIMENSIONLESS: Quantity = q("Dimensionless", "Dimensionless", ONE, false);
