//! Small dense neural networks with every parameter in one flat `f32` buffer,
//! on this crate's own allocation-free matrix kernels (`kernels`, with AVX2
//! and AVX-512 paths on x86-64); nalgebra serves only as the tests' and the
//! benchmark's reference product.
//!
//! # Parameter layout
//!
//! An [`Mlp`] with sizes `[n0, n1, ..., nL]` has `L` linear layers. Its
//! parameters are one `&[f32]` of [`Mlp::n_params`] values, laid out layer after
//! layer; layer `l` (input `n_l`, output `n_{l+1}`) is
//!
//! | what | shape | order | length |
//! |---|---|---|---|
//! | weight `W_l` | `n_{l+1} × n_l` | column-major: `W[o][i]` at `weight + i·n_{l+1} + o` (the transpose of PyTorch's row-major `Linear.weight`) | `n_{l+1}·n_l` |
//! | bias `b_l` (only with biases) | `n_{l+1}` | | `n_{l+1}` |
//!
//! Offsets are in [`Layer`]. Because the buffer is one slice, a weight broadcast
//! is a single copy and a receiver runs its forward pass on the received bytes
//! in place; gradients and optimiser moments use the same layout.
//!
//! # Batches
//!
//! A batch of `B` inputs is `B` contiguous vectors (`x[b·n0 + i]`); outputs are
//! `B` contiguous vectors of `nL`.
//! Hidden layers apply their [`Activation`] (ReLU unless
//! [`Mlp::with_activation`] says tanh), then dropout in training mode; the
//! output layer is linear. [`Workspace`] holds the activations a backward pass needs and grows
//! only when a larger batch than ever before arrives, so forward and backward
//! allocate nothing once warmed up.
//!
//! ```
//! use rlcore::nn::{Init, Mlp, Mode, Workspace};
//! let net = Mlp::new(&[6, 32, 3], false, 0.0).unwrap();
//! let mut params = vec![0.0; net.n_params()];
//! let mut rng = rlcore::rng::seeded(1);
//! net.init_params(&mut params, Init::XavierNormal, &mut rng);
//! let mut ws = Workspace::default();
//! let q = net.forward(&params, &[0.0; 6], 1, &mut ws, Mode::Eval);
//! assert_eq!(q.len(), 3);
//! ```

mod activation;
mod adam;
mod dropout;
mod init;
mod kernels;
#[cfg(target_arch = "x86_64")]
mod kernels_x86;
mod linear;
mod loss;
mod mlp;
mod regularisation;

pub use activation::{Activation, argmax, log_softmax, relu_backward, relu_forward, softmax};
pub use adam::{Adam, AdamConfig, clip_grad_norm};
pub use init::Init;
pub use loss::{huber, mse, policy_gradient};
pub use mlp::{Layer, Mlp, Mode, Workspace};
pub use regularisation::WeightPenalty;

/// Flush denormal floats to zero in this thread's arithmetic (x86-64 `FTZ`
/// and `DAZ`; a no-op elsewhere), as `torch.set_flush_denormal(True)` does.
///
/// Adam's second moments decay towards the denormal range for weights whose
/// gradient is zero (dead ReLUs); on x86 denormal arithmetic is tens of times
/// slower, which made the DQN update 40 % slower. Training threads call this
/// once; it changes results only where values are below `1.2e-38`.
pub fn flush_denormals() {
    #[cfg(target_arch = "x86_64")]
    // SAFETY: setting the FTZ (bit 15) and DAZ (bit 6) flags of MXCSR only
    // changes how this thread rounds subnormal floats.
    #[allow(deprecated)]
    unsafe {
        use std::arch::x86_64::{_mm_getcsr, _mm_setcsr};
        _mm_setcsr(_mm_getcsr() | 0x8040);
    }
}

/// Why a network could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum NnError {
    /// Fewer than two sizes, or a zero size.
    #[error("invalid layer sizes {0:?}: need at least input and output, all non-zero")]
    InvalidSizes(Vec<usize>),
    /// Dropout probability outside [0, 1).
    #[error("dropout probability {0} is outside [0, 1)")]
    InvalidDropout(f32),
}
