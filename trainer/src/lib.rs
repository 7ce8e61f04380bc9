//! `trainer`: the host side of the toolchain.
//!
//! - [`sim`]: the 2D world simulator (grids, laser, differential drive, episodes, rewards),
//!   free of learning code so that the SIL harness can reuse it;
//! - [`maps`]: map_server files, built-in maps, procedural families, rendering;
//! - [`expert`], [`demos`]: the move_base-style expert planner and its recorded demonstrations;
//! - [`nn`], [`optim`], [`il`]: batched forward, backward and forward-mode passes on nalgebra
//!   matrices with the `gemm` crate's kernels, Adam, behaviour cloning;
//! - [`rl`]: CPO and TRPO, checkpoints, resumable runs; [`zoo`]: the paper's Table II recipes;
//! - [`eval`]: policies on fixed pairs, against the expert;
//! - [`params`], [`export`]: host-side network parameters and their export to weights files
//!   through `policy-core`'s encoder and quantiser;
//! - [`plot`]: PNG training curves and evaluation bars (the paper's Fig. 4 and Fig. 6);
//! - [`baseline`]: the classical map-less stack (move_base with a rolling costmap, navfn,
//!   DWA and its recoveries) that every evaluation table compares with;
//! - [`bench`]: simulator and learning speed.

pub mod architecture;
pub mod baseline;
pub mod batch;
pub mod bench;
pub mod cli;
pub mod demos;
pub mod eval;
pub mod expert;
pub mod export;
pub mod il;
pub mod import;

pub mod nn;
pub mod optim;
pub mod params;
pub mod plot;
pub mod reproduction;
pub mod rl;

pub mod stop;
pub mod study;
pub mod sweep;
pub mod zoo;
