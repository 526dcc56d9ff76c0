//! x86-64 SIMD versions of the two layer products (AVX-512F, and AVX2 with
//! FMA), chosen at run time by [`super::kernels`]. The portable versions there
//! are the reference these are tested against.
//!
//! Both keep a tile of `C` in vector registers for the whole `k` loop and
//! handle ragged edges with masked loads and stores, which never touch memory
//! outside the masked-in lanes, so the kernels read and write exactly the
//! elements the portable code does.
//!
//! # Safety
//! Every function here is `unsafe`: the caller guarantees the CPU feature
//! and that the slices hold every element the strides reach (the public
//! wrappers in `kernels` assert this before calling).

use std::arch::x86_64::*;

// ---------- AVX-512F ----------

/// Mask of the first `n` (≤ 16) lanes.
#[inline(always)]
fn mask16(n: usize) -> __mmask16 {
    if n >= 16 { 0xffff } else { ((1u32 << n) - 1) as __mmask16 }
}

/// `C = A·B`, see `kernels::gemm_nn`; tiles of 8 rows × 32 columns.
#[target_feature(enable = "avx512f")]
#[allow(clippy::too_many_arguments)]
pub(super) unsafe fn gemm_nn_avx512(
    m: usize,
    kdim: usize,
    n: usize,
    a: *const f32,
    (ars, acs): (usize, usize),
    b: *const f32,
    ldb: usize,
    c: *mut f32,
    ldc: usize,
) {
    let mut j0 = 0;
    while j0 < n {
        let cols = (n - j0).min(32);
        let (m0, m1) = (mask16(cols.min(16)), mask16(cols.saturating_sub(16)));
        let mut r0 = 0;
        // SAFETY (all calls): the caller's bounds cover rows r0.., columns j0..j0+cols.
        while r0 + 8 <= m {
            unsafe { tile_nn_avx512::<8>(kdim, a, (ars, acs), r0, b, ldb, j0, (m0, m1), c, ldc) };
            r0 += 8;
        }
        while r0 < m {
            unsafe { tile_nn_avx512::<1>(kdim, a, (ars, acs), r0, b, ldb, j0, (m0, m1), c, ldc) };
            r0 += 1;
        }
        j0 += 32;
    }
}

#[inline(always)]
#[allow(clippy::too_many_arguments)]
unsafe fn tile_nn_avx512<const R: usize>(
    kdim: usize,
    a: *const f32,
    (ars, acs): (usize, usize),
    r0: usize,
    b: *const f32,
    ldb: usize,
    j0: usize,
    (m0, m1): (__mmask16, __mmask16),
    c: *mut f32,
    ldc: usize,
) {
    unsafe {
        let mut lo = [_mm512_setzero_ps(); R];
        let mut hi = [_mm512_setzero_ps(); R];
        for k in 0..kdim {
            let bp = b.add(k * ldb + j0);
            let b0 = _mm512_maskz_loadu_ps(m0, bp);
            let b1 = _mm512_maskz_loadu_ps(m1, bp.add(16));
            let ap = a.add(r0 * ars + k * acs);
            for r in 0..R {
                let av = _mm512_set1_ps(*ap.add(r * ars));
                lo[r] = _mm512_fmadd_ps(av, b0, lo[r]);
                hi[r] = _mm512_fmadd_ps(av, b1, hi[r]);
            }
        }
        for r in 0..R {
            let cp = c.add((r0 + r) * ldc + j0);
            _mm512_mask_storeu_ps(cp, m0, lo[r]);
            _mm512_mask_storeu_ps(cp.add(16), m1, hi[r]);
        }
    }
}

/// `C = A·Bᵀ`, see `kernels::gemm_nt`; tiles of 4 × 4 dot products of 16 lanes.
#[target_feature(enable = "avx512f")]
#[allow(clippy::too_many_arguments)]
pub(super) unsafe fn gemm_nt_avx512(
    m: usize,
    kdim: usize,
    n: usize,
    a: *const f32,
    lda: usize,
    b: *const f32,
    ldb: usize,
    c: *mut f32,
    ldc: usize,
) {
    let mut r0 = 0;
    while r0 < m {
        let rows = (m - r0).min(4);
        let mut j0 = 0;
        while j0 < n {
            let cols = (n - j0).min(4);
            // SAFETY: rows and columns within the caller's bounds.
            unsafe {
                match (rows, cols) {
                    (4, 4) => tile_nt_avx512::<4, 4>(kdim, a, lda, r0, b, ldb, j0, c, ldc),
                    _ => {
                        for r in r0..r0 + rows {
                            tile_nt_avx512::<1, 1>(kdim, a, lda, r, b, ldb, j0, c, ldc);
                            for j in j0 + 1..j0 + cols {
                                tile_nt_avx512::<1, 1>(kdim, a, lda, r, b, ldb, j, c, ldc);
                            }
                        }
                    }
                }
            }
            j0 += cols;
        }
        r0 += rows;
    }
}

#[inline(always)]
#[allow(clippy::too_many_arguments)]
unsafe fn tile_nt_avx512<const TR: usize, const TC: usize>(
    kdim: usize,
    a: *const f32,
    lda: usize,
    r0: usize,
    b: *const f32,
    ldb: usize,
    j0: usize,
    c: *mut f32,
    ldc: usize,
) {
    unsafe {
        let mut acc = [[_mm512_setzero_ps(); TC]; TR];
        let mut k = 0;
        while k < kdim {
            let mk = mask16(kdim - k);
            let mut bv = [_mm512_setzero_ps(); TC];
            for (j, v) in bv.iter_mut().enumerate() {
                *v = _mm512_maskz_loadu_ps(mk, b.add((j0 + j) * ldb + k));
            }
            for (r, acc_r) in acc.iter_mut().enumerate() {
                let av = _mm512_maskz_loadu_ps(mk, a.add((r0 + r) * lda + k));
                for j in 0..TC {
                    acc_r[j] = _mm512_fmadd_ps(av, bv[j], acc_r[j]);
                }
            }
            k += 16;
        }
        for (r, acc_r) in acc.iter().enumerate() {
            for (j, v) in acc_r.iter().enumerate() {
                *c.add((r0 + r) * ldc + j0 + j) = _mm512_reduce_add_ps(*v);
            }
        }
    }
}

// ---------- AVX2 + FMA ----------

/// Lane mask of the first `n` (≤ 8) lanes, for `maskload`/`maskstore`.
#[inline(always)]
unsafe fn mask8(n: usize) -> __m256i {
    unsafe { _mm256_cmpgt_epi32(_mm256_set1_epi32(n.min(8) as i32), _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7)) }
}

/// `C = A·B`, see `kernels::gemm_nn`; tiles of 4 rows × 16 columns.
#[target_feature(enable = "avx2,fma")]
#[allow(clippy::too_many_arguments)]
pub(super) unsafe fn gemm_nn_avx2(
    m: usize,
    kdim: usize,
    n: usize,
    a: *const f32,
    (ars, acs): (usize, usize),
    b: *const f32,
    ldb: usize,
    c: *mut f32,
    ldc: usize,
) {
    let mut j0 = 0;
    while j0 < n {
        let cols = (n - j0).min(16);
        // SAFETY: masks select only columns below n; rows within the caller's bounds.
        unsafe {
            let masks = (mask8(cols), mask8(cols.saturating_sub(8)));
            let mut r0 = 0;
            while r0 + 4 <= m {
                tile_nn_avx2::<4>(kdim, a, (ars, acs), r0, b, ldb, j0, masks, c, ldc);
                r0 += 4;
            }
            while r0 < m {
                tile_nn_avx2::<1>(kdim, a, (ars, acs), r0, b, ldb, j0, masks, c, ldc);
                r0 += 1;
            }
        }
        j0 += 16;
    }
}

#[inline(always)]
#[allow(clippy::too_many_arguments)]
unsafe fn tile_nn_avx2<const R: usize>(
    kdim: usize,
    a: *const f32,
    (ars, acs): (usize, usize),
    r0: usize,
    b: *const f32,
    ldb: usize,
    j0: usize,
    (m0, m1): (__m256i, __m256i),
    c: *mut f32,
    ldc: usize,
) {
    unsafe {
        let mut lo = [_mm256_setzero_ps(); R];
        let mut hi = [_mm256_setzero_ps(); R];
        for k in 0..kdim {
            let bp = b.add(k * ldb + j0);
            let b0 = _mm256_maskload_ps(bp, m0);
            let b1 = _mm256_maskload_ps(bp.add(8), m1);
            let ap = a.add(r0 * ars + k * acs);
            for r in 0..R {
                let av = _mm256_set1_ps(*ap.add(r * ars));
                lo[r] = _mm256_fmadd_ps(av, b0, lo[r]);
                hi[r] = _mm256_fmadd_ps(av, b1, hi[r]);
            }
        }
        for r in 0..R {
            let cp = c.add((r0 + r) * ldc + j0);
            _mm256_maskstore_ps(cp, m0, lo[r]);
            _mm256_maskstore_ps(cp.add(8), m1, hi[r]);
        }
    }
}

/// `C = A·Bᵀ`, see `kernels::gemm_nt`; tiles of 4 × 2 dot products of 8 lanes.
#[target_feature(enable = "avx2,fma")]
#[allow(clippy::too_many_arguments)]
pub(super) unsafe fn gemm_nt_avx2(
    m: usize,
    kdim: usize,
    n: usize,
    a: *const f32,
    lda: usize,
    b: *const f32,
    ldb: usize,
    c: *mut f32,
    ldc: usize,
) {
    let mut r0 = 0;
    while r0 < m {
        let rows = (m - r0).min(4);
        let mut j0 = 0;
        while j0 < n {
            let cols = (n - j0).min(2);
            // SAFETY: rows and columns within the caller's bounds.
            unsafe {
                if (rows, cols) == (4, 2) {
                    tile_nt_avx2::<4, 2>(kdim, a, lda, r0, b, ldb, j0, c, ldc);
                } else {
                    for r in r0..r0 + rows {
                        for j in j0..j0 + cols {
                            tile_nt_avx2::<1, 1>(kdim, a, lda, r, b, ldb, j, c, ldc);
                        }
                    }
                }
            }
            j0 += cols;
        }
        r0 += rows;
    }
}

#[inline(always)]
#[allow(clippy::too_many_arguments)]
unsafe fn tile_nt_avx2<const TR: usize, const TC: usize>(
    kdim: usize,
    a: *const f32,
    lda: usize,
    r0: usize,
    b: *const f32,
    ldb: usize,
    j0: usize,
    c: *mut f32,
    ldc: usize,
) {
    unsafe {
        let mut acc = [[_mm256_setzero_ps(); TC]; TR];
        let mut k = 0;
        while k < kdim {
            let mk = mask8(kdim - k);
            let mut bv = [_mm256_setzero_ps(); TC];
            for (j, v) in bv.iter_mut().enumerate() {
                *v = _mm256_maskload_ps(b.add((j0 + j) * ldb + k), mk);
            }
            for (r, acc_r) in acc.iter_mut().enumerate() {
                let av = _mm256_maskload_ps(a.add((r0 + r) * lda + k), mk);
                for j in 0..TC {
                    acc_r[j] = _mm256_fmadd_ps(av, bv[j], acc_r[j]);
                }
            }
            k += 8;
        }
        for (r, acc_r) in acc.iter().enumerate() {
            for (j, v) in acc_r.iter().enumerate() {
                // Horizontal sum: 8 → 4 → 2 → 1 lanes.
                let s4 = _mm_add_ps(_mm256_castps256_ps128(*v), _mm256_extractf128_ps(*v, 1));
                let s2 = _mm_add_ps(s4, _mm_movehl_ps(s4, s4));
                let s1 = _mm_add_ss(s2, _mm_shuffle_ps(s2, s2, 1));
                *c.add((r0 + r) * ldc + j0 + j) = _mm_cvtss_f32(s1);
            }
        }
    }
}
