//! `trainer`: the host side of the toolchain.
//!
//! - [`sim`]: the 2D world simulator (grids, laser, differential drive, episodes, rewards),
//!   free of learning code so that the SIL harness can reuse it;
//! - [`maps`]: map_server files, built-in maps, procedural families, rendering;
//! - [`nn`]: batched forward and backward passes on nalgebra (the start of the learning side);
//! - [`eval`]: policies on fixed pairs, against the expert;
//! - [`params`], [`export`]: host-side network parameters and their export to weights files
//!   through `policy-core`'s encoder and quantiser;
//! - [`plot`]: PNG training curves and evaluation bars (the paper's Fig. 4 and Fig. 6).

pub mod bench;
pub mod cli;
pub mod demos;
pub mod eval;
pub mod expert;
pub mod export;
pub mod il;
pub mod maps;
pub mod nn;
pub mod optim;
pub mod params;
pub mod plot;
pub mod rl;
pub mod sim;
pub mod zoo;
