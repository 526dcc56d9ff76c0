//! The linear (fully connected) layer, `y = W x + b`, forward and backward on
//! slices of the flat parameter buffer.
//!
//! The weights of a layer are stored column-major (`W[o][i]` at
//! `i·fan_out + o`, nalgebra's native order), i.e. as the row-major
//! `fan_in × fan_out` matrix `Wᵀ`. A batch of inputs is a row-major
//! `batch × fan_in` matrix `X`, so the forward pass is `Y = X·Wᵀ` and every
//! product streams contiguous rows.

use super::kernels::{gemm_nn, gemm_nt};
use super::mlp::Layer;

/// `Y = X·Wᵀ + b` for a batch: `x` is `batch × in`, `y` is `batch × out`.
pub(crate) fn forward(layer: &Layer, params: &[f32], x: &[f32], y: &mut [f32], batch: usize) {
    let (fi, fo) = (layer.fan_in, layer.fan_out);
    let wt = &params[layer.weight..layer.weight + fi * fo];
    gemm_nn(batch, fi, fo, x, (fi, 1), wt, fo, y, fo);
    if let Some(off) = layer.bias {
        let b = &params[off..off + fo];
        for row in y[..batch * fo].chunks_exact_mut(fo) {
            for (yi, bi) in row.iter_mut().zip(b) {
                *yi += bi;
            }
        }
    }
}

/// Gradients of a layer given `dy = ∂L/∂Y` (`batch × out`): writes `∂L/∂W`
/// and `∂L/∂b` into `grads` (same layout as the parameters, overwritten) and,
/// when `dx` is given, `∂L/∂X = dY·W` (`batch × in`).
pub(crate) fn backward(
    layer: &Layer,
    params: &[f32],
    x: &[f32],
    dy: &[f32],
    grads: &mut [f32],
    dx: Option<&mut [f32]>,
    batch: usize,
) {
    let (fi, fo) = (layer.fan_in, layer.fan_out);
    let dy = &dy[..fo * batch];
    // ∂L/∂Wᵀ (in × out) = Xᵀ·dY, reading X (batch × in) with swapped strides.
    gemm_nn(fi, batch, fo, x, (1, fi), dy, fo, &mut grads[layer.weight..layer.weight + fi * fo], fo);
    if let Some(off) = layer.bias {
        let gb = &mut grads[off..off + fo];
        gb.fill(0.0);
        for row in dy.chunks_exact(fo) {
            for (g, d) in gb.iter_mut().zip(row) {
                *g += d;
            }
        }
    }
    if let Some(dx) = dx {
        // ∂L/∂X[b][i] = Σ_o dY[b][o]·Wᵀ[i][o]: rows of dY against rows of Wᵀ.
        let wt = &params[layer.weight..layer.weight + fi * fo];
        gemm_nt(batch, fo, fi, dy, fo, wt, fo, dx, fi);
    }
}
