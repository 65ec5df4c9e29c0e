//! The checks every field goes through: finite, positive, in range, a point, a box.

use nalgebra::Vector3;

use super::{BoxSpec, MissionError, Problem};
use crate::geometry::{Cuboid, CuboidError, Point};

pub(super) fn finite(field: impl core::fmt::Display, v: f64) -> Result<f64, MissionError> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(MissionError::at(field, Problem::NotFinite))
    }
}

pub(super) fn positive(field: impl core::fmt::Display, v: f64) -> Result<f64, MissionError> {
    let v = finite(&field, v)?;
    if v > 0.0 {
        Ok(v)
    } else {
        Err(MissionError::at(field, Problem::NotPositive(v)))
    }
}

pub(super) fn non_negative(field: impl core::fmt::Display, v: f64) -> Result<f64, MissionError> {
    let v = finite(&field, v)?;
    if v >= 0.0 {
        Ok(v)
    } else {
        Err(MissionError::at(field, Problem::Negative(v)))
    }
}

pub(super) fn in_range(
    field: impl core::fmt::Display,
    v: f64,
    min: f64,
    max: f64,
) -> Result<f64, MissionError> {
    let value = finite(&field, v)?;
    if (min..=max).contains(&value) {
        Ok(value)
    } else {
        Err(MissionError::at(
            field,
            Problem::OutOfRange { value, min, max },
        ))
    }
}

pub(super) fn finite_point(
    field: impl core::fmt::Display,
    p: &[f64; 3],
) -> Result<Point, MissionError> {
    if p.iter().all(|c| c.is_finite()) {
        Ok(Vector3::from(*p))
    } else {
        Err(MissionError::at(field, Problem::NotFinite))
    }
}

pub(super) fn cuboid(field: impl core::fmt::Display, b: &BoxSpec) -> Result<Cuboid, MissionError> {
    Cuboid::new(Vector3::from(b.min), Vector3::from(b.max)).map_err(|e| {
        let problem = match e {
            CuboidError::NotFinite => Problem::NotFinite,
            CuboidError::Empty(axis) => Problem::EmptyBox(axis),
        };
        MissionError::at(field, problem)
    })
}
