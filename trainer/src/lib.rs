//! `trainer`: the host side of the toolchain. For now: host-side network parameters and the
//! export of weights files through `policy-core`'s encoder and quantiser.

pub mod export;
pub mod params;
