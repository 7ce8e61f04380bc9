//! Reinforcement learning: the paper's fine-tuning stage (Pfeiffer et al. 2018, Sec. III-C),
//! CPO with the collision as a constraint, or TRPO with a collision penalty.
//!
//! Read top to bottom: [`config`] (every hyper-parameter, its default, its source),
//! [`rollout`] (sampling), [`gae`] (advantages), [`gaussian`] (the policy, its log-likelihood
//! gradient and exact Fisher-vector products), [`cg`], [`cpo`] (the step and the line
//! search), [`value`] (the value function's trust-region fit), [`learner`] (one iteration),
//! [`checkpoint`] and [`run`] (runs on disk, resume), [`export`] (a checkpoint's policy as a
//! weights file).

pub mod cg;
pub mod checkpoint;
pub mod config;
pub mod cpo;
pub mod export;
pub mod gae;
pub mod gaussian;
pub mod learner;
pub mod rollout;
pub mod run;
pub mod selection;
pub mod settings;
pub mod setup;
pub mod value;
