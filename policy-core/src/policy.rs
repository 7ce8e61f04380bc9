//! A decoded model with its observation pipeline: scan and target in, (v, omega) out.

pub use crate::action::Action;
use crate::mlp::{InferError, Workspace, check_input, forward_f32, forward_int8};
use crate::obs::{ObsError, ObsReport, Target, observe};
use crate::weights::{DecodeError, Model, NumericKind};

/// Why [`Policy::step`] produced no action.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum StepError {
    /// The scan or target could not be turned into an observation.
    Observation(ObsError),
    /// The network could not be evaluated.
    Inference(InferError),
}

impl From<ObsError> for StepError {
    fn from(e: ObsError) -> Self {
        StepError::Observation(e)
    }
}

impl From<InferError> for StepError {
    fn from(e: InferError) -> Self {
        StepError::Inference(e)
    }
}

impl core::fmt::Display for StepError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            StepError::Observation(e) => write!(f, "observation: {e}"),
            StepError::Inference(e) => write!(f, "inference: {e}"),
        }
    }
}

impl core::error::Error for StepError {
    fn source(&self) -> Option<&(dyn core::error::Error + 'static)> {
        match self {
            StepError::Observation(e) => Some(e),
            StepError::Inference(e) => Some(e),
        }
    }
}

/// A navigation policy u = pi(y, g) ready to run.
#[derive(Clone, Debug, PartialEq)]
pub struct Policy<'a> {
    model: Model<'a>,
}

impl<'a> Policy<'a> {
    /// Decodes a weights file (see [`Model::from_bytes`]).
    pub fn from_bytes(file: &'a [u8]) -> Result<Self, DecodeError> {
        Model::from_bytes(file).map(Policy::new)
    }

    /// Wraps a decoded model.
    pub fn new(model: Model<'a>) -> Self {
        Policy { model }
    }

    /// The model.
    pub fn model(&self) -> &Model<'a> {
        &self.model
    }

    /// The output layer's tanh values in [-1, 1] for an observation, before de-normalisation.
    pub fn raw_output<const WIDTH: usize>(
        &self,
        observation: &[f32],
        workspace: &mut Workspace<WIDTH>,
    ) -> Result<[f32; 2], InferError> {
        self.raw_output_probed(observation, workspace, |_| {})
    }

    /// [`Policy::raw_output`], calling `on_layer(l)` as soon as layer l is computed (layer 0
    /// includes the quantisation of the input): a hook for per-layer timing on the target.
    pub fn raw_output_probed<const WIDTH: usize>(
        &self,
        observation: &[f32],
        workspace: &mut Workspace<WIDTH>,
        mut on_layer: impl FnMut(usize),
    ) -> Result<[f32; 2], InferError> {
        check_input::<WIDTH>(&self.model, observation)?;
        let out = match self.model.header().numeric {
            NumericKind::F32 => forward_f32(&self.model, observation, &mut workspace.real, &mut on_layer)?,
            NumericKind::Int8 => forward_int8(
                &self.model,
                observation,
                &mut workspace.quantised,
                &mut workspace.lanes.0,
                &mut on_layer,
            )?,
        };
        if out.iter().all(|t| t.is_finite()) { Ok(out) } else { Err(InferError::NonFiniteOutput) }
    }

    /// The action for an observation (as built by [`crate::obs::observe`]).
    pub fn act<const WIDTH: usize>(
        &self,
        observation: &[f32],
        workspace: &mut Workspace<WIDTH>,
    ) -> Result<Action, InferError> {
        self.act_probed(observation, workspace, |_| {})
    }

    /// [`Policy::act`] with the per-layer hook of [`Policy::raw_output_probed`].
    pub fn act_probed<const WIDTH: usize>(
        &self,
        observation: &[f32],
        workspace: &mut Workspace<WIDTH>,
        on_layer: impl FnMut(usize),
    ) -> Result<Action, InferError> {
        let [tv, tw] = self.raw_output_probed(observation, workspace, on_layer)?;
        let [rv, rw] = &self.model.header().actions;
        Ok(Action { v: rv.denormalise(tv), omega: rw.denormalise(tw) })
    }

    /// Builds the observation from `scan`, `target` and the command sent in the previous
    /// period (read only by models whose observation has
    /// [`crate::obs::ObsConfig::previous_command`]) into the workspace (see
    /// [`Workspace::observation`]) and returns the action and what the scan contained.
    pub fn step<const WIDTH: usize>(
        &self,
        scan: &[f32],
        target: Target,
        previous: Action,
        workspace: &mut Workspace<WIDTH>,
    ) -> Result<(Action, ObsReport), StepError> {
        let config = &self.model.header().observation;
        let report = observe(config, scan, target, previous, &mut workspace.observation)?;
        let observation = workspace.observation;
        let len = config.observation_len();
        let observation = observation
            .get(..len)
            .ok_or(InferError::InputLength { expected: len, found: observation.len() })?;
        let action = self.act(observation, workspace)?;
        Ok((action, report))
    }
}
