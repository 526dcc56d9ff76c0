//! x86-64 SIMD versions of the two layer products, written once over a
//! vector type ([`Lanes`]) and compiled for AVX-512F (16 lanes) and AVX2+FMA
//! (8 lanes); [`super::kernels`] picks one at run time. The portable versions
//! there are the reference these are tested against.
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

/// A vector of `f32` lanes and the operations the kernels need.
trait Lanes: Copy {
    /// Lanes per vector.
    const N: usize;
    /// Which lanes a masked load or store touches.
    type Mask: Copy;
    unsafe fn zero() -> Self;
    unsafe fn splat(x: f32) -> Self;
    /// The first `min(n, N)` lanes.
    unsafe fn mask(n: usize) -> Self::Mask;
    /// Masked-in lanes from `p`, zero elsewhere.
    unsafe fn load(p: *const f32, m: Self::Mask) -> Self;
    unsafe fn store(p: *mut f32, v: Self, m: Self::Mask);
    /// `a·b + c`, fused.
    unsafe fn fma(a: Self, b: Self, c: Self) -> Self;
    /// Sum of the lanes.
    unsafe fn sum(self) -> f32;
}

#[derive(Clone, Copy)]
struct Avx512(__m512);

impl Lanes for Avx512 {
    const N: usize = 16;
    type Mask = __mmask16;
    #[inline(always)]
    unsafe fn zero() -> Self {
        unsafe { Avx512(_mm512_setzero_ps()) }
    }
    #[inline(always)]
    unsafe fn splat(x: f32) -> Self {
        unsafe { Avx512(_mm512_set1_ps(x)) }
    }
    #[inline(always)]
    unsafe fn mask(n: usize) -> __mmask16 {
        if n >= 16 { 0xffff } else { ((1u32 << n) - 1) as __mmask16 }
    }
    #[inline(always)]
    unsafe fn load(p: *const f32, m: __mmask16) -> Self {
        unsafe { Avx512(_mm512_maskz_loadu_ps(m, p)) }
    }
    #[inline(always)]
    unsafe fn store(p: *mut f32, v: Self, m: __mmask16) {
        unsafe { _mm512_mask_storeu_ps(p, m, v.0) }
    }
    #[inline(always)]
    unsafe fn fma(a: Self, b: Self, c: Self) -> Self {
        unsafe { Avx512(_mm512_fmadd_ps(a.0, b.0, c.0)) }
    }
    #[inline(always)]
    unsafe fn sum(self) -> f32 {
        unsafe { _mm512_reduce_add_ps(self.0) }
    }
}

#[derive(Clone, Copy)]
struct Avx2(__m256);

impl Lanes for Avx2 {
    const N: usize = 8;
    type Mask = __m256i;
    #[inline(always)]
    unsafe fn zero() -> Self {
        unsafe { Avx2(_mm256_setzero_ps()) }
    }
    #[inline(always)]
    unsafe fn splat(x: f32) -> Self {
        unsafe { Avx2(_mm256_set1_ps(x)) }
    }
    #[inline(always)]
    unsafe fn mask(n: usize) -> __m256i {
        unsafe { _mm256_cmpgt_epi32(_mm256_set1_epi32(n.min(8) as i32), _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7)) }
    }
    #[inline(always)]
    unsafe fn load(p: *const f32, m: __m256i) -> Self {
        unsafe { Avx2(_mm256_maskload_ps(p, m)) }
    }
    #[inline(always)]
    unsafe fn store(p: *mut f32, v: Self, m: __m256i) {
        unsafe { _mm256_maskstore_ps(p, m, v.0) }
    }
    #[inline(always)]
    unsafe fn fma(a: Self, b: Self, c: Self) -> Self {
        unsafe { Avx2(_mm256_fmadd_ps(a.0, b.0, c.0)) }
    }
    #[inline(always)]
    unsafe fn sum(self) -> f32 {
        // 8 → 4 → 2 → 1 lanes.
        unsafe {
            let s4 = _mm_add_ps(_mm256_castps256_ps128(self.0), _mm256_extractf128_ps(self.0, 1));
            let s2 = _mm_add_ps(s4, _mm_movehl_ps(s4, s4));
            _mm_cvtss_f32(_mm_add_ss(s2, _mm_shuffle_ps(s2, s2, 1)))
        }
    }
}

/// `C = A·B` (see `kernels::gemm_nn`) in tiles of `R` rows × two vectors of
/// columns; left-over rows one at a time.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
unsafe fn gemm_nn<V: Lanes, const R: usize>(
    m: usize,
    kdim: usize,
    n: usize,
    a: *const f32,
    astr: (usize, usize),
    b: *const f32,
    ldb: usize,
    c: *mut f32,
    ldc: usize,
) {
    let mut j0 = 0;
    while j0 < n {
        let cols = n - j0;
        // SAFETY: masks select only columns below n; rows within the caller's bounds.
        unsafe {
            let masks = (V::mask(cols), V::mask(cols.saturating_sub(V::N)));
            let mut r0 = 0;
            while r0 + R <= m {
                tile_nn::<V, R>(kdim, a, astr, r0, b, ldb, j0, masks, c, ldc);
                r0 += R;
            }
            while r0 < m {
                tile_nn::<V, 1>(kdim, a, astr, r0, b, ldb, j0, masks, c, ldc);
                r0 += 1;
            }
        }
        j0 += 2 * V::N;
    }
}

#[inline(always)]
#[allow(clippy::too_many_arguments)]
unsafe fn tile_nn<V: Lanes, const R: usize>(
    kdim: usize,
    a: *const f32,
    (ars, acs): (usize, usize),
    r0: usize,
    b: *const f32,
    ldb: usize,
    j0: usize,
    (m0, m1): (V::Mask, V::Mask),
    c: *mut f32,
    ldc: usize,
) {
    unsafe {
        let mut lo = [V::zero(); R];
        let mut hi = [V::zero(); R];
        for k in 0..kdim {
            let bp = b.add(k * ldb + j0);
            let (b0, b1) = (V::load(bp, m0), V::load(bp.add(V::N), m1));
            let ap = a.add(r0 * ars + k * acs);
            for r in 0..R {
                let av = V::splat(*ap.add(r * ars));
                lo[r] = V::fma(av, b0, lo[r]);
                hi[r] = V::fma(av, b1, hi[r]);
            }
        }
        for r in 0..R {
            let cp = c.add((r0 + r) * ldc + j0);
            V::store(cp, lo[r], m0);
            V::store(cp.add(V::N), hi[r], m1);
        }
    }
}

/// `C = A·Bᵀ` (see `kernels::gemm_nt`) in tiles of `TR × TC` dot products;
/// ragged tiles one dot product at a time.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
unsafe fn gemm_nt<V: Lanes, const TR: usize, const TC: usize>(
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
        let rows = (m - r0).min(TR);
        let mut j0 = 0;
        while j0 < n {
            let cols = (n - j0).min(TC);
            // SAFETY: rows and columns within the caller's bounds.
            unsafe {
                if rows == TR && cols == TC {
                    tile_nt::<V, TR, TC>(kdim, a, lda, r0, b, ldb, j0, c, ldc);
                } else {
                    for r in r0..r0 + rows {
                        for j in j0..j0 + cols {
                            tile_nt::<V, 1, 1>(kdim, a, lda, r, b, ldb, j, c, ldc);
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
unsafe fn tile_nt<V: Lanes, const TR: usize, const TC: usize>(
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
        let mut acc = [[V::zero(); TC]; TR];
        let mut k = 0;
        while k < kdim {
            let mk = V::mask(kdim - k);
            let mut bv = [V::zero(); TC];
            for (j, v) in bv.iter_mut().enumerate() {
                *v = V::load(b.add((j0 + j) * ldb + k), mk);
            }
            for (r, acc_r) in acc.iter_mut().enumerate() {
                let av = V::load(a.add((r0 + r) * lda + k), mk);
                for j in 0..TC {
                    acc_r[j] = V::fma(av, bv[j], acc_r[j]);
                }
            }
            k += V::N;
        }
        for (r, acc_r) in acc.iter().enumerate() {
            for (j, v) in acc_r.iter().enumerate() {
                *c.add((r0 + r) * ldc + j0 + j) = v.sum();
            }
        }
    }
}

macro_rules! entry_points {
    ($($(#[$doc:meta])* $name:ident = $inner:ident::<$($g:tt),+> for $feat:literal ($($arg:ident: $ty:ty),*);)+) => {$(
        $(#[$doc])*
        #[target_feature(enable = $feat)]
        #[allow(clippy::too_many_arguments)]
        pub(super) unsafe fn $name($($arg: $ty),*) {
            // SAFETY: the caller guarantees the feature and the bounds.
            unsafe { $inner::<$($g),+>($($arg),*) }
        }
    )+};
}

entry_points! {
    /// `C = A·B` with AVX-512F: tiles of 8 rows × 32 columns.
    gemm_nn_avx512 = gemm_nn::<Avx512, 8> for "avx512f"
        (m: usize, kdim: usize, n: usize, a: *const f32, astr: (usize, usize), b: *const f32, ldb: usize, c: *mut f32, ldc: usize);
    /// `C = A·B` with AVX2 and FMA: tiles of 4 rows × 16 columns.
    gemm_nn_avx2 = gemm_nn::<Avx2, 4> for "avx2,fma"
        (m: usize, kdim: usize, n: usize, a: *const f32, astr: (usize, usize), b: *const f32, ldb: usize, c: *mut f32, ldc: usize);
    /// `C = A·Bᵀ` with AVX-512F: 4 × 4 dot products of 16 lanes.
    gemm_nt_avx512 = gemm_nt::<Avx512, 4, 4> for "avx512f"
        (m: usize, kdim: usize, n: usize, a: *const f32, lda: usize, b: *const f32, ldb: usize, c: *mut f32, ldc: usize);
    /// `C = A·Bᵀ` with AVX2 and FMA: 4 × 2 dot products of 8 lanes.
    gemm_nt_avx2 = gemm_nt::<Avx2, 4, 2> for "avx2,fma"
        (m: usize, kdim: usize, n: usize, a: *const f32, lda: usize, b: *const f32, ldb: usize, c: *mut f32, ldc: usize);
}
