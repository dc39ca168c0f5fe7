//! Export of a trained policy to ONNX, the format Unitree RL Lab's and
//! Isaac Lab's deploy paths load: one input `obs` `[1, obs_dim]`, one output
//! `actions` `[1, action_dim]`, the deterministic action (the Gaussian's
//! mean) with the observation normalizer folded in as `Sub` and `Mul`, and
//! its clip, when it has one, as `Clip`.
//!
//! The graph is a chain of `Gemm` (`transB = 1`, our weights being
//! PyTorch-style `[out, in]`) and activation nodes, opset 18, float32.
//!
//! The protobuf messages are written by hand, as the TensorBoard writer
//! does: the few ONNX messages a dense network needs take about a hundred
//! lines, while the Rust crates that carry the ONNX schema are whole
//! inference engines (tract-onnx takes minutes to compile). The tests read
//! the files back with tract and compare its outputs with ours.

mod protobuf;

use protobuf::Message;
use randpol_core::checkpoint::InferencePolicy;
use randpol_core::nn::{Activation, DenseLayer};

/// ONNX IR version 8 (ONNX 1.13+) and the default-domain opset.
const IR_VERSION: u64 = 8;
pub const OPSET: u64 = 18;
/// `TensorProto.DataType.FLOAT`.
const FLOAT: u64 = 1;

/// The ONNX bytes of `policy`'s deterministic action.
pub fn policy_to_onnx(policy: &InferencePolicy, producer: &str) -> Vec<u8> {
    let layers = policy.model().policy_layers();
    let normalizer = policy.normalizer().map(|n| n.f32_mean_and_inv_std());
    let clip = policy.normalizer().and_then(|n| n.clip);
    dense_chain_to_onnx(
        policy.obs_dim(),
        normalizer
            .as_ref()
            .map(|(m, i)| (m.as_slice(), i.as_slice())),
        clip,
        &layers,
        producer,
    )
}

/// A chain `clip((obs - mean) * inv_std) -> layer -> ... -> actions`.
pub fn dense_chain_to_onnx(
    obs_dim: usize,
    normalizer: Option<(&[f32], &[f32])>,
    clip: Option<f32>,
    layers: &[DenseLayer<'_>],
    producer: &str,
) -> Vec<u8> {
    assert!(!layers.is_empty(), "a policy has at least one layer");
    let mut graph = Message::default();
    let mut initializers = Vec::new();
    let mut x = "obs".to_string();
    if let Some((mean, inv_std)) = normalizer {
        initializers.push(tensor("obs_mean", &[1, obs_dim as u64], mean));
        initializers.push(tensor("obs_inv_std", &[1, obs_dim as u64], inv_std));
        graph.message(1, &node("Sub", &[&x, "obs_mean"], "obs_centered", &[]));
        graph.message(
            1,
            &node(
                "Mul",
                &["obs_centered", "obs_inv_std"],
                "obs_normalized",
                &[],
            ),
        );
        x = "obs_normalized".into();
        if let Some(c) = clip {
            initializers.push(tensor("obs_clip_min", &[], &[-c]));
            initializers.push(tensor("obs_clip_max", &[], &[c]));
            graph.message(
                1,
                &node(
                    "Clip",
                    &[&x, "obs_clip_min", "obs_clip_max"],
                    "obs_clipped",
                    &[],
                ),
            );
            x = "obs_clipped".into();
        }
    }
    let last = layers.len() - 1;
    for (l, layer) in layers.iter().enumerate() {
        let (w, b) = (format!("layer{l}.weight"), format!("layer{l}.bias"));
        initializers.push(tensor(
            &w,
            &[layer.out_dim as u64, layer.in_dim as u64],
            layer.weight,
        ));
        initializers.push(tensor(&b, &[layer.out_dim as u64], layer.bias));
        let linear = if l == last && layer.activation.is_none() {
            "actions".to_string()
        } else {
            format!("layer{l}.linear")
        };
        graph.message(
            1,
            &node(
                "Gemm",
                &[&x, &w, &b],
                &linear,
                &[int_attribute("transB", 1)],
            ),
        );
        x = linear;
        if let Some(act) = layer.activation {
            let out = if l == last {
                "actions".to_string()
            } else {
                format!("layer{l}.out")
            };
            let (op, attrs) = match act {
                Activation::Elu => ("Elu", vec![float_attribute("alpha", 1.0)]),
                Activation::Relu => ("Relu", vec![]),
                Activation::Tanh => ("Tanh", vec![]),
            };
            graph.message(1, &node(op, &[&x], &out, &attrs));
            x = out;
        }
    }
    graph.string(2, "randpol_policy");
    for t in &initializers {
        graph.message(5, t);
    }
    graph.message(11, &value_info("obs", &[1, obs_dim as u64]));
    graph.message(
        12,
        &value_info("actions", &[1, layers[last].out_dim as u64]),
    );

    let mut opset = Message::default();
    opset.string(1, "");
    opset.varint(2, OPSET);
    let mut model = Message::default();
    model.varint(1, IR_VERSION);
    model.string(2, producer);
    model.message(7, &graph);
    model.message(8, &opset);
    model.into_bytes()
}

/// `TensorProto`: dims (1), data_type (2), name (8), raw_data (9, little-endian).
fn tensor(name: &str, dims: &[u64], data: &[f32]) -> Message {
    assert_eq!(
        dims.iter().product::<u64>() as usize,
        data.len(),
        "tensor {name}: dims {dims:?} do not match {} values",
        data.len()
    );
    let mut t = Message::default();
    for &d in dims {
        t.varint(1, d);
    }
    t.varint(2, FLOAT);
    t.string(8, name);
    let raw: Vec<u8> = data.iter().flat_map(|x| x.to_le_bytes()).collect();
    t.bytes(9, &raw);
    t
}

/// `NodeProto`: input (1), output (2), name (3), op_type (4), attribute (5).
fn node(op: &str, inputs: &[&str], output: &str, attributes: &[Message]) -> Message {
    let mut n = Message::default();
    for i in inputs {
        n.string(1, i);
    }
    n.string(2, output);
    n.string(3, &format!("{op}:{output}"));
    n.string(4, op);
    for a in attributes {
        n.message(5, a);
    }
    n
}

/// `AttributeProto` of type INT (2): name (1), i (3), type (20).
fn int_attribute(name: &str, value: i64) -> Message {
    let mut a = Message::default();
    a.string(1, name);
    a.varint(3, value as u64);
    a.varint(20, 2);
    a
}

/// `AttributeProto` of type FLOAT (1): name (1), f (2), type (20).
fn float_attribute(name: &str, value: f32) -> Message {
    let mut a = Message::default();
    a.string(1, name);
    a.fixed32(2, value.to_bits());
    a.varint(20, 1);
    a
}

/// `ValueInfoProto` of a float tensor with a fixed shape:
/// name (1), type (2) = TypeProto { tensor_type (1) = { elem_type (1), shape (2) } }.
fn value_info(name: &str, dims: &[u64]) -> Message {
    let mut shape = Message::default();
    for &d in dims {
        let mut dim = Message::default();
        dim.varint(1, d);
        shape.message(1, &dim);
    }
    let mut tensor_type = Message::default();
    tensor_type.varint(1, FLOAT);
    tensor_type.message(2, &shape);
    let mut ty = Message::default();
    ty.message(1, &tensor_type);
    let mut v = Message::default();
    v.string(1, name);
    v.message(2, &ty);
    v
}
