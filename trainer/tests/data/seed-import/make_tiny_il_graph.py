"""Writes tiny_il_graph.pb and tiny_il_graph.json: a small network in the layout of the seed's
frozen IL graph (ethz-asl/rl-navigation initial_weights/simple_model/model.pb: float Consts
Actor/Weights/{h1,h2,h3,out} stored inputs x outputs, Actor/Biases/{b1,b2,b3,out}, tanh hidden
layers, output tanh * [0.55, pi/2] + [0.35, 0]) with 38-5-4-3-2 layers and random values, and
TensorFlow's own outputs for three inputs: the reference `trainer import --il-graph` is tested
against (trainer/tests/seed_import.rs).

    python3 -m venv venv && venv/bin/pip install numpy tensorflow-cpu
    venv/bin/python make_tiny_il_graph.py      # TensorFlow 2.22.0 made the committed files
"""
import json

import numpy as np
import tensorflow as tf

tf1 = tf.compat.v1
rng = np.random.default_rng(2018)
sizes = [38, 5, 4, 3, 2]
weight_names, bias_names = ["h1", "h2", "h3", "out"], ["b1", "b2", "b3", "out"]
graph = tf.Graph()
with graph.as_default():
    x = tf1.placeholder(tf.float32, [None, 38], name="data_input")
    h = x
    for i, (a, b) in enumerate(zip(sizes[:-1], sizes[1:])):
        w = tf.constant(rng.normal(0, 0.5, (a, b)).astype(np.float32), name="Actor/Weights/" + weight_names[i])
        bias = tf.constant(rng.normal(0, 0.1, (b,)).astype(np.float32), name="Actor/Biases/" + bias_names[i])
        h = tf.matmul(h, w) + bias
        if i < 3:
            h = tf.tanh(h)
    scale = tf.constant([0.55, np.pi / 2], dtype=tf.float32)
    offset = tf.constant([0.35, 0.0], dtype=tf.float32)
    prediction = tf.add(tf.tanh(h) * scale, offset, name="model_inference")
    with open("tiny_il_graph.pb", "wb") as f:
        f.write(graph.as_graph_def().SerializeToString())
    inputs = np.sin(np.arange(3 * 38, dtype=np.float32) * np.float32(0.37)).reshape(3, 38)
    with tf1.Session(graph=graph) as session:
        outputs = session.run(prediction, {x: inputs})
with open("tiny_il_graph.json", "w") as f:
    json.dump(
        {
            "source": "TensorFlow " + tf.__version__ + " running make_tiny_il_graph.py",
            "inputs": inputs.tolist(),
            "model_inference": outputs.astype(float).tolist(),
        },
        f,
    )
