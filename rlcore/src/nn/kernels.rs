//! Allocation-free matrix-multiply kernels for the layer passes.
//!
//! nalgebra's `gemm` hands large products to `matrixmultiply`, which allocates
//! a packing buffer on every call; the training hot loop must not allocate, so
//! the three products a dense layer needs are written here as register-tiled
//! loops over row-major slices. They are checked against nalgebra's product in
//! the tests, and `launcher bench` reports their FLOP rate against nalgebra's on
//! a large product.
//!
//! - [`gemm_nn`]: `C = A·B` (broadcast-and-FMA along rows of `B`; `A` may be
//!   strided, which gives `Xᵀ·dY` for the weight gradient for free);
//! - [`gemm_nt`]: `C = A·Bᵀ` (dot products along rows of `A` and `B`).
//!
//! On x86-64 the products run as AVX-512F or AVX2+FMA code
//! ([`super::kernels_x86`], chosen once at run time); elsewhere as the
//! portable code below, which is also the tests' reference. Results are
//! deterministic on a given machine; the paths round differently (fused or
//! not, and dot products summed in a different lane order).

#[cfg(target_arch = "x86_64")]
use super::kernels_x86 as x86;

/// Columns of `C` per tile in [`gemm_nn`] (two AVX2 registers; AVX-512 uses 32).
const NC: usize = 16;
/// Rows of `C` per tile in [`gemm_nn`] (AVX-512 uses 8).
const MR: usize = 4;
/// Lanes of a dot-product accumulator in [`gemm_nt`].
const L: usize = 8;

/// `c[r·ldc + j] = (accumulate ? c : 0) + Σ_k a[r·ars + k·acs] · b[k·ldb + j]`
/// for `r < m`, `j < n`, `k < kdim`.
#[allow(clippy::too_many_arguments)]
pub(crate) fn gemm_nn(
    m: usize,
    kdim: usize,
    n: usize,
    a: &[f32],
    (ars, acs): (usize, usize),
    b: &[f32],
    ldb: usize,
    c: &mut [f32],
    ldc: usize,
) {
    assert!(m == 0 || kdim == 0 || a.len() > (m - 1) * ars + (kdim - 1) * acs);
    assert!(kdim == 0 || b.len() >= (kdim - 1) * ldb + n);
    assert!(m == 0 || c.len() >= (m - 1) * ldc + n);
    #[cfg(target_arch = "x86_64")]
    match simd() {
        // SAFETY: the CPU has the feature, and the asserts above bound every access.
        Simd::Avx512 => {
            return unsafe {
                x86::gemm_nn_avx512(m, kdim, n, a.as_ptr(), (ars, acs), b.as_ptr(), ldb, c.as_mut_ptr(), ldc)
            };
        }
        Simd::Avx2 => {
            return unsafe {
                x86::gemm_nn_avx2(m, kdim, n, a.as_ptr(), (ars, acs), b.as_ptr(), ldb, c.as_mut_ptr(), ldc)
            };
        }
        Simd::None => {}
    }
    gemm_nn_impl::<MR, NC>(m, kdim, n, a, (ars, acs), b, ldb, c, ldc);
}

/// `c[r·ldc + j] = Σ_k a[r·lda + k] · b[j·ldb + k]` for `r < m`, `j < n`, `k < kdim`.
#[allow(clippy::too_many_arguments)]
pub(crate) fn gemm_nt(
    m: usize,
    kdim: usize,
    n: usize,
    a: &[f32],
    lda: usize,
    b: &[f32],
    ldb: usize,
    c: &mut [f32],
    ldc: usize,
) {
    assert!(m == 0 || a.len() >= (m - 1) * lda + kdim);
    assert!(n == 0 || b.len() >= (n - 1) * ldb + kdim);
    assert!(m == 0 || c.len() >= (m - 1) * ldc + n);
    #[cfg(target_arch = "x86_64")]
    match simd() {
        // SAFETY: the CPU has the feature, and the asserts above bound every access.
        Simd::Avx512 => {
            return unsafe { x86::gemm_nt_avx512(m, kdim, n, a.as_ptr(), lda, b.as_ptr(), ldb, c.as_mut_ptr(), ldc) };
        }
        Simd::Avx2 => {
            return unsafe { x86::gemm_nt_avx2(m, kdim, n, a.as_ptr(), lda, b.as_ptr(), ldb, c.as_mut_ptr(), ldc) };
        }
        Simd::None => {}
    }
    gemm_nt_impl(m, kdim, n, a, lda, b, ldb, c, ldc);
}

/// The widest vector instructions this CPU offers the kernels.
#[cfg(target_arch = "x86_64")]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Simd {
    Avx512,
    Avx2,
    None,
}

/// Detected once; `RLCORE_SIMD=avx2|none` caps it (to compare paths).
#[cfg(target_arch = "x86_64")]
pub(crate) fn simd() -> Simd {
    use std::sync::OnceLock;
    static LEVEL: OnceLock<Simd> = OnceLock::new();
    *LEVEL.get_or_init(|| {
        let cap = std::env::var("RLCORE_SIMD").unwrap_or_default();
        let avx2 = std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma");
        if cap != "avx2" && cap != "none" && avx2 && std::arch::is_x86_feature_detected!("avx512f") {
            Simd::Avx512
        } else if cap != "none" && avx2 {
            Simd::Avx2
        } else {
            Simd::None
        }
    })
}

/// Register-tiled `C = A·B`: tiles of `R` rows × `W` columns of `C` stay in
/// registers while `k` runs; each element is summed in `k` order, so the
/// result does not depend on the tile shape.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn gemm_nn_impl<const R: usize, const W: usize>(
    m: usize,
    kdim: usize,
    n: usize,
    a: &[f32],
    astr: (usize, usize),
    b: &[f32],
    ldb: usize,
    c: &mut [f32],
    ldc: usize,
) {
    let mut j0 = 0;
    while j0 < n {
        let cols = W.min(n - j0);
        let mut r0 = 0;
        while r0 + R <= m {
            tile_nn::<R, W>(kdim, a, astr, r0, b, ldb, j0, cols, c, ldc);
            r0 += R;
        }
        while r0 < m {
            tile_nn::<1, W>(kdim, a, astr, r0, b, ldb, j0, cols, c, ldc);
            r0 += 1;
        }
        j0 += cols;
    }
}

/// One `R × cols` tile of `C = A·B` (`cols ≤ W`; a narrower tile reads B
/// through a zero-padded copy of each row).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn tile_nn<const R: usize, const W: usize>(
    kdim: usize,
    a: &[f32],
    (ars, acs): (usize, usize),
    r0: usize,
    b: &[f32],
    ldb: usize,
    j0: usize,
    cols: usize,
    c: &mut [f32],
    ldc: usize,
) {
    let mut acc = [[0.0f32; W]; R];
    if cols == W {
        for k in 0..kdim {
            let bk: &[f32; W] = b[k * ldb + j0..k * ldb + j0 + W].try_into().unwrap_or(&[0.0; W]);
            fma_row::<R, W>(&mut acc, a, (ars, acs), r0, k, bk);
        }
    } else {
        let mut padded = [0.0f32; W];
        for k in 0..kdim {
            padded[..cols].copy_from_slice(&b[k * ldb + j0..k * ldb + j0 + cols]);
            fma_row::<R, W>(&mut acc, a, (ars, acs), r0, k, &padded);
        }
    }
    for (r, acc_r) in acc.iter().enumerate() {
        c[(r0 + r) * ldc + j0..(r0 + r) * ldc + j0 + cols].copy_from_slice(&acc_r[..cols]);
    }
}

/// `acc[r] += A[r0 + r][k] · bk` for the `R` rows of a tile. (A function, not
/// a closure: closures do not inherit the caller's target features.)
#[inline(always)]
fn fma_row<const R: usize, const W: usize>(
    acc: &mut [[f32; W]; R],
    a: &[f32],
    (ars, acs): (usize, usize),
    r0: usize,
    k: usize,
    bk: &[f32; W],
) {
    for (r, acc_r) in acc.iter_mut().enumerate() {
        let av = a[(r0 + r) * ars + k * acs];
        for (x, &bv) in acc_r.iter_mut().zip(bk) {
            *x += av * bv;
        }
    }
}

#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn gemm_nt_impl(
    m: usize,
    kdim: usize,
    n: usize,
    a: &[f32],
    lda: usize,
    b: &[f32],
    ldb: usize,
    c: &mut [f32],
    ldc: usize,
) {
    const TR: usize = 4;
    const TC: usize = 2;
    let k_full = kdim - kdim % L;
    let mut r0 = 0;
    while r0 < m {
        let rows = TR.min(m - r0);
        let mut j0 = 0;
        while j0 < n {
            let cols = TC.min(n - j0);
            let mut acc = [[[0.0f32; L]; TC]; TR];
            let mut k = 0;
            while k < k_full {
                for (r, acc_r) in acc.iter_mut().enumerate().take(rows) {
                    let ar: &[f32; L] = a[(r0 + r) * lda + k..(r0 + r) * lda + k + L].try_into().unwrap_or(&[0.0; L]);
                    for (j, acc_rj) in acc_r.iter_mut().enumerate().take(cols) {
                        let bj: &[f32; L] =
                            b[(j0 + j) * ldb + k..(j0 + j) * ldb + k + L].try_into().unwrap_or(&[0.0; L]);
                        for ((x, &av), &bv) in acc_rj.iter_mut().zip(ar).zip(bj) {
                            *x += av * bv;
                        }
                    }
                }
                k += L;
            }
            for r in 0..rows {
                for j in 0..cols {
                    let lanes = &acc[r][j];
                    // Pairwise sum of the lanes, then the scalar tail.
                    let mut s = ((lanes[0] + lanes[4]) + (lanes[1] + lanes[5]))
                        + ((lanes[2] + lanes[6]) + (lanes[3] + lanes[7]));
                    for kk in k_full..kdim {
                        s += a[(r0 + r) * lda + kk] * b[(j0 + j) * ldb + kk];
                    }
                    c[(r0 + r) * ldc + j0 + j] = s;
                }
            }
            j0 += cols;
        }
        r0 += rows;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::DMatrix;
    use rand::Rng as _;

    fn random(rows: usize, cols: usize, rng: &mut crate::rng::Rng) -> DMatrix<f32> {
        DMatrix::from_fn(rows, cols, |_, _| rng.random_range(-1.0..1.0))
    }

    /// Row-major copy of a matrix.
    fn rm(x: &DMatrix<f32>) -> Vec<f32> {
        x.transpose().as_slice().to_vec()
    }

    fn close(got: &[f32], want: &DMatrix<f32>) {
        for (g, w) in got.iter().zip(rm(want)) {
            assert!((g - w).abs() < 1e-4 * (1.0 + w.abs()), "{g} vs {w}");
        }
    }

    #[test]
    fn both_kernels_match_nalgebra_on_awkward_shapes() {
        let mut rng = crate::rng::seeded(9);
        for &(m, k, n) in &[(1, 6, 256), (32, 6, 256), (32, 256, 256), (5, 17, 19), (32, 256, 3), (3, 3, 1), (7, 1, 33)]
        {
            let a = random(m, k, &mut rng);
            let b = random(k, n, &mut rng);
            let want = &a * &b;
            let mut c = vec![f32::NAN; m * n];
            gemm_nn(m, k, n, &rm(&a), (k, 1), &rm(&b), n, &mut c, n);
            close(&c, &want);
            // A given transposed through its strides.
            let at = rm(&a.transpose());
            gemm_nn(m, k, n, &at, (1, m), &rm(&b), n, &mut c, n);
            close(&c, &want);
            // C = A·Bᵀ with B's rows being the columns of `b`.
            let bt = rm(&b.transpose());
            gemm_nt(m, k, n, &rm(&a), k, &bt, k, &mut c, n);
            close(&c, &want);
        }
    }

    /// Every path this CPU can run (portable, AVX2, AVX-512) against nalgebra.
    #[test]
    fn every_available_path_matches_nalgebra() {
        let mut rng = crate::rng::seeded(10);
        for &(m, k, n) in &[(9, 40, 35), (32, 256, 3), (1, 6, 256), (33, 17, 64)] {
            let a = random(m, k, &mut rng);
            let b = random(k, n, &mut rng);
            let want = &a * &b;
            let (ra, rb, bt) = (rm(&a), rm(&b), rm(&b.transpose()));
            let mut c = vec![f32::NAN; m * n];
            gemm_nn_impl::<MR, NC>(m, k, n, &ra, (k, 1), &rb, n, &mut c, n);
            close(&c, &want);
            gemm_nt_impl(m, k, n, &ra, k, &bt, k, &mut c, n);
            close(&c, &want);
            #[cfg(target_arch = "x86_64")]
            {
                let avx2 = std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma");
                let avx512 = std::arch::is_x86_feature_detected!("avx512f");
                // SAFETY: features checked; the matrices are exactly m×k, k×n, m×n.
                unsafe {
                    if avx2 {
                        x86::gemm_nn_avx2(m, k, n, ra.as_ptr(), (k, 1), rb.as_ptr(), n, c.as_mut_ptr(), n);
                        close(&c, &want);
                        x86::gemm_nt_avx2(m, k, n, ra.as_ptr(), k, bt.as_ptr(), k, c.as_mut_ptr(), n);
                        close(&c, &want);
                    }
                    if avx512 {
                        x86::gemm_nn_avx512(m, k, n, ra.as_ptr(), (k, 1), rb.as_ptr(), n, c.as_mut_ptr(), n);
                        close(&c, &want);
                        x86::gemm_nt_avx512(m, k, n, ra.as_ptr(), k, bt.as_ptr(), k, c.as_mut_ptr(), n);
                        close(&c, &want);
                    }
                }
            }
        }
    }
}
