//! `trainer`: the host side of the toolchain, the learning on top of `navsim` (the simulator,
//! the maps, the expert planner and the evaluation, free of learning code).
//!
//! - [`demos`]: the expert's recorded demonstrations;
//! - [`nn`], [`optim`], [`il`]: batched forward, backward and forward-mode passes on nalgebra
//!   matrices with the `gemm` crate's kernels, Adam, behaviour cloning;
//! - [`architecture`], [`rl`]: the networks; CPO and TRPO, checkpoints, resumable runs;
//!   [`zoo`]: the paper's Table II recipes;
//! - [`eval`]: policies and the baseline on fixed pairs, through `navsim::evaluation`;
//!   [`study`]: why they fail;
//! - [`params`], [`export`], [`import`]: host-side network parameters, their export to weights
//!   files through `policy-core`'s encoder and quantiser, the seed's networks imported;
//! - [`plot`]: PNG training curves and evaluation bars (the paper's Fig. 4 and Fig. 6);
//! - [`baseline`]: the classical map-less stack (move_base with a rolling costmap, navfn,
//!   DWA and its recoveries) that every evaluation table compares with;
//! - [`bench`]: simulator and learning speed; [`sweep`], [`reproduction`]: many runs, on
//!   Slurm or here, and the paper's comparisons over them;
//! - [`cli`]: the command line, a thin layer over the above.

pub mod architecture;
pub mod baseline;
pub mod batch;
pub mod bench;
pub mod cli;
pub mod demos;
pub mod eval;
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
