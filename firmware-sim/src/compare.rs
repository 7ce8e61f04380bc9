//! Accuracy of a candidate weights file (typically int8) against a reference (its f32 source)
//! on the same observations, in physical units.

use crate::synthetic::Sample;
use policy_core::mlp::DefaultWorkspace;
use policy_core::{Policy, obs};
use serde::Serialize;

/// Error statistics of one action component.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct ErrorStats {
    /// Mean absolute error, physical units.
    pub mean_abs: f64,
    /// Largest absolute error, physical units.
    pub max_abs: f64,
    /// Mean absolute error as a percentage of the component's range (hi - lo).
    pub mean_percent_of_range: f64,
    /// Largest absolute error as a percentage of the range.
    pub max_percent_of_range: f64,
}

/// The comparison of two policies on a set of observations.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Comparison {
    /// Observations compared.
    pub observations: usize,
    /// Linear velocity, m/s.
    pub v: ErrorStats,
    /// Angular velocity, rad/s.
    pub w: ErrorStats,
}

/// Why a comparison could not be made.
#[derive(Debug, PartialEq)]
pub enum CompareError {
    /// The two files describe different observation pipelines or action ranges.
    Incompatible(&'static str),
    /// A policy step failed on a sample.
    Step(usize, policy_core::StepError),
}

impl std::fmt::Display for CompareError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            CompareError::Incompatible(why) => write!(f, "the files cannot be compared: {why}"),
            CompareError::Step(sample, e) => write!(f, "sample {sample}: {e}"),
        }
    }
}

impl std::error::Error for CompareError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            CompareError::Step(_, e) => Some(e),
            CompareError::Incompatible(_) => None,
        }
    }
}

/// Runs both policies on every sample (the reference builds the observation, both act on it).
pub fn compare(
    reference: &Policy<'_>,
    candidate: &Policy<'_>,
    samples: &[Sample],
) -> Result<Comparison, CompareError> {
    let (rh, ch) = (reference.model().header(), candidate.model().header());
    if rh.observation != ch.observation {
        return Err(CompareError::Incompatible("observation configurations differ"));
    }
    if rh.actions != ch.actions {
        return Err(CompareError::Incompatible("action ranges differ"));
    }
    let mut ws = DefaultWorkspace::new();
    let mut observation = [0.0f32; obs::MAX_OBSERVATION];
    let len = rh.observation.observation_len();
    let (mut sum, mut max) = ([0.0f64; 2], [0.0f64; 2]);
    for (i, sample) in samples.iter().enumerate() {
        obs::observe(&rh.observation, &sample.scan, sample.target, sample.previous, &mut observation)
            .map_err(|e| CompareError::Step(i, e.into()))?;
        let input = &observation[..len];
        let a = reference.act(input, &mut ws).map_err(|e| CompareError::Step(i, e.into()))?;
        let b = candidate.act(input, &mut ws).map_err(|e| CompareError::Step(i, e.into()))?;
        for (k, err) in [(a.v - b.v).abs(), (a.omega - b.omega).abs()].into_iter().enumerate() {
            sum[k] += f64::from(err);
            max[k] = max[k].max(f64::from(err));
        }
    }
    let n = samples.len().max(1) as f64;
    let stats = |k: usize| {
        let range = f64::from(rh.actions[k].hi - rh.actions[k].lo);
        ErrorStats {
            mean_abs: sum[k] / n,
            max_abs: max[k],
            mean_percent_of_range: 100.0 * sum[k] / n / range,
            max_percent_of_range: 100.0 * max[k] / range,
        }
    };
    Ok(Comparison { observations: samples.len(), v: stats(0), w: stats(1) })
}
