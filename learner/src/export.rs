//! `learner export`: a saved policy as a `safetensors` file, for PyTorch.
//!
//! Tensor names follow an `nn.Sequential` of `Linear` and `ReLU` layers (or
//! `Tanh`, as `__metadata__`'s `activation` says), so
//! `model.load_state_dict(safetensors.torch.load_file(path))` fills
//!
//! ```python
//! nn.Sequential(nn.Linear(6, 256, bias=False), nn.ReLU(),
//!               nn.Linear(256, 256, bias=False), nn.ReLU(),
//!               nn.Linear(256, 3, bias=False))
//! ```
//!
//! | tensor | shape | what |
//! |---|---|---|
//! | `{2l}.weight` | `[out_l, in_l]` | layer `l`'s weights (`l` = 0, 1, ...; index `2l` because a ReLU follows each hidden layer) |
//! | `{2l}.bias` | `[out_l]` | its biases, when the network has them |
//!
//! All `F32`, row-major (PyTorch's layout; this project stores `W` column-major,
//! so the export transposes). `__metadata__` holds `algo`, `env`, `n_actions`
//! and `activation` (`relu` or `tanh`).
//!
//! The file: an 8-byte little-endian header length `N`, `N` bytes of JSON
//! (padded with spaces to a multiple of 8), then the tensors' bytes, each at
//! its `data_offsets` from the end of the header.

use crate::policy_file::SavedPolicy;
use rlcore::nn::NnError;
use serde_json::{Map, Value, json};

/// The `safetensors` bytes of `policy`.
///
/// # Errors
/// The saved shape is not a valid network.
pub fn to_safetensors(policy: &SavedPolicy) -> Result<Vec<u8>, NnError> {
    let net = policy.network()?;
    let mut header = Map::new();
    let mut data: Vec<u8> = Vec::with_capacity(policy.params.len() * 4);
    for (l, layer) in net.layers().iter().enumerate() {
        let (n_in, n_out) = (layer.fan_in, layer.fan_out);
        let w = &policy.params[layer.weight..layer.weight + n_in * n_out];
        let start = data.len();
        // Stored column-major (W[o][i] at i·out + o); PyTorch wants [out][in] row-major.
        for o in 0..n_out {
            for i in 0..n_in {
                data.extend_from_slice(&w[i * n_out + o].to_le_bytes());
            }
        }
        header.insert(
            format!("{}.weight", 2 * l),
            json!({"dtype": "F32", "shape": [n_out, n_in], "data_offsets": [start, data.len()]}),
        );
        if let Some(b) = layer.bias {
            let start = data.len();
            for v in &policy.params[b..b + n_out] {
                data.extend_from_slice(&v.to_le_bytes());
            }
            header.insert(
                format!("{}.bias", 2 * l),
                json!({"dtype": "F32", "shape": [n_out], "data_offsets": [start, data.len()]}),
            );
        }
    }
    header.insert(
        "__metadata__".into(),
        json!({
            "algo": policy.algo,
            "env": policy.env,
            "n_actions": policy.n_actions.to_string(),
            "activation": policy.activation.name(),
        }),
    );
    let mut text = Value::Object(header).to_string().into_bytes();
    while !text.len().is_multiple_of(8) {
        text.push(b' ');
    }
    let mut out = Vec::with_capacity(8 + text.len() + data.len());
    out.extend_from_slice(&(text.len() as u64).to_le_bytes());
    out.extend_from_slice(&text);
    out.extend_from_slice(&data);
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn weights_are_exported_row_major_under_sequential_names() {
        // 2 inputs → 3 hidden (bias) → 1 output (bias); parameters 0, 1, 2, ...
        let net = rlcore::nn::Mlp::new(&[2, 3, 1], true, 0.0).unwrap();
        let policy = SavedPolicy {
            algo: "dqn".into(),
            env: "acrobot-v1".into(),
            layer_sizes: vec![2, 3, 1],
            bias: true,
            n_actions: 1,
            params: (0..net.n_params()).map(|i| i as f32).collect(),
            activation: rlcore::nn::Activation::Tanh,
        };
        let bytes = to_safetensors(&policy).unwrap();
        let n = u64::from_le_bytes(bytes[..8].try_into().unwrap()) as usize;
        assert_eq!(n % 8, 0);
        let header: Value = serde_json::from_slice(&bytes[8..8 + n]).unwrap();
        let data = &bytes[8 + n..];
        let tensor = |name: &str| -> (Vec<u64>, Vec<f32>) {
            let t = &header[name];
            let shape = t["shape"].as_array().unwrap().iter().map(|d| d.as_u64().unwrap()).collect();
            let (a, b) =
                (t["data_offsets"][0].as_u64().unwrap() as usize, t["data_offsets"][1].as_u64().unwrap() as usize);
            (shape, data[a..b].chunks(4).map(|c| f32::from_le_bytes(c.try_into().unwrap())).collect())
        };
        let layer0 = net.layers()[0];
        let (shape, w0) = tensor("0.weight");
        assert_eq!(shape, [3, 2]);
        // Row o, column i is W[o][i], stored at i·out + o.
        for o in 0..3 {
            for i in 0..2 {
                assert_eq!(w0[o * 2 + i], (layer0.weight + i * 3 + o) as f32);
            }
        }
        assert_eq!(tensor("0.bias").0, [3]);
        assert_eq!(tensor("2.weight").0, [1, 3]);
        assert_eq!(tensor("2.bias").1, [(net.n_params() - 1) as f32]);
        assert_eq!(header["__metadata__"]["env"], "acrobot-v1");
        assert_eq!(header["__metadata__"]["activation"], "tanh");
        assert_eq!(data.len(), net.n_params() * 4);
    }
}
