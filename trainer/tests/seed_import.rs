//! `trainer import --il-graph` against TensorFlow itself: `tests/data/seed-import/` holds a
//! small GraphDef in the layout of the seed's frozen IL graph and TensorFlow's outputs for it
//! (made by `make_tiny_il_graph.py` there).

use policy_core::Model;
use serde_json::Value;
use trainer::architecture::IL_ACTIONS;
use trainer::export::import_f32;
use trainer::import::{Source, il_graph_weights};

#[test]
fn an_imported_il_graph_computes_what_tensorflow_computed() {
    let dir = format!("{}/tests/data/seed-import", env!("CARGO_MANIFEST_DIR"));
    let graph = std::fs::read(format!("{dir}/tiny_il_graph.pb")).unwrap();
    let reference: Value =
        serde_json::from_str(&std::fs::read_to_string(format!("{dir}/tiny_il_graph.json")).unwrap()).unwrap();
    let source = Source { name: "tiny", recipe: "test", iterations: 0, git_commit: "unknown" };
    let file = il_graph_weights(&graph, source).unwrap();
    let model = Model::from_bytes(&file).unwrap();
    assert_eq!(model.header().provenance.model, "tiny");
    assert_eq!(model.header().actions, IL_ACTIONS);
    let params = import_f32(&model).unwrap();
    assert_eq!(params.sizes(), vec![38, 5, 4, 3, 2]);
    let inputs = reference["inputs"].as_array().unwrap();
    let outputs = reference["model_inference"].as_array().unwrap();
    for (input, expected) in inputs.iter().zip(outputs) {
        let x: Vec<f32> = input.as_array().unwrap().iter().map(|v| v.as_f64().unwrap() as f32).collect();
        let t = params.forward_f64(&x, false).pop().unwrap();
        for (k, range) in IL_ACTIONS.iter().enumerate() {
            let ours = f64::from(range.lo) + f64::from(range.hi - range.lo) * (t[k] + 1.0) / 2.0;
            let theirs = expected[k].as_f64().unwrap();
            assert!((ours - theirs).abs() < 1e-5, "output {k}: ours {ours}, TensorFlow {theirs}");
        }
    }
}

#[test]
fn a_graph_without_the_network_is_refused_by_name() {
    let source = Source { name: "x", recipe: "test", iterations: 0, git_commit: "unknown" };
    let err = il_graph_weights(&[], source).unwrap_err();
    assert_eq!(err.to_string(), "the graph has no float Const `Actor/Weights/h1`");
}
