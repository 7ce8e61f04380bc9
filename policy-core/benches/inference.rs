//! One policy step on the host, f32 and int8, on the shipped example weights (the paper's
//! 38-1000-300-100-2 network). Criterion's throughput line is in multiply-accumulates:
//! "Melem/s" reads as million MACs per second.
//!
//! `cargo bench -p policy-core --bench inference`

// Test and benchmark code: a failed expectation should panic loudly.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, clippy::indexing_slicing)]

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use policy_core::mlp::DefaultWorkspace;
use policy_core::obs::{Action, ObsConfig, observe};
use policy_core::{Policy, Target};
use std::hint::black_box;

static F32_WEIGHTS: &[u8] = include_bytes!("../../weights/example-random-f32.postcard");
static INT8_WEIGHTS: &[u8] = include_bytes!("../../weights/example-random-int8.postcard");

/// A corridor 1.6 m wide with a wall 4 m ahead: a scan with structure in every sector.
fn corridor_scan() -> Vec<f32> {
    (0..1080)
        .map(|i| {
            let angle = (-135.0 + 0.25 * i as f32).to_radians();
            let (s, c) = angle.sin_cos();
            let side = if s.abs() > 1e-6 { 0.8 / s.abs() } else { f32::INFINITY };
            let front = if c > 1e-6 { 4.0 / c } else { f32::INFINITY };
            side.min(front).min(30.0)
        })
        .collect()
}

fn inference(c: &mut Criterion) {
    let scan = corridor_scan();
    let target = Target { x: 3.0, y: 0.5 };
    let mut observation = [0.0f32; 38];
    observe(&ObsConfig::PAPER, &scan, target, Action::STOP, &mut observation).unwrap();
    eprintln!("workspace: {} bytes (static)", std::mem::size_of::<DefaultWorkspace>());

    c.bench_function("observe (1080 beams -> 38 values)", |b| {
        b.iter(|| {
            observe(&ObsConfig::PAPER, black_box(&scan), target, Action::STOP, &mut observation).unwrap()
        })
    });
    let mut group = c.benchmark_group("policy step");
    for (name, file) in [("f32", F32_WEIGHTS), ("int8", INT8_WEIGHTS)] {
        let policy = Policy::from_bytes(file).unwrap();
        eprintln!("{name}: {} bytes of weights, {} MACs per step", file.len(), policy.model().macs());
        let mut ws = DefaultWorkspace::new();
        group.throughput(Throughput::Elements(policy.model().macs() as u64));
        group.bench_function(name, |b| b.iter(|| policy.act(black_box(&observation), &mut ws).unwrap()));
    }
    group.finish();
    c.bench_function("decode + CRC of the f32 file (1.5 MB)", |b| {
        b.iter(|| Policy::from_bytes(black_box(F32_WEIGHTS)).unwrap())
    });
}

criterion_group!(benches, inference);
criterion_main!(benches);
