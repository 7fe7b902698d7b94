/* SIMD helpers shared by the kernels: the AVX2 switch, sin/cos in turns, and vector operations
 * on VW float lanes (16 with AVX-512, 8 with AVX2). */
#ifndef RPM_SIMD_H
#define RPM_SIMD_H
#include <math.h>
#include <stdint.h>
#include <string.h>
/* The AVX2 paths use FMA too: a build with -mavx2 alone takes the SSE/scalar paths. */
#if defined(__AVX2__) && defined(__FMA__)
#define RPM_AVX2 1
#else
#define RPM_AVX2 0
#endif
#if RPM_AVX2
#include <immintrin.h>
#endif

#define TILE 256

/* sin(2 pi u), cos(2 pi u) for |u| <= 1/2: u = h - v with h in {0, +-1/2} and |v| <= 1/4, then minimax
 * polynomials in w = v^2 (error below 1.4e-6 of full scale; float32 phase rounding is larger). */
#define SIN_1 6.283168792724609f
#define SIN_3 -41.3378791809082f
#define SIN_5 81.3677749633789f
#define SIN_7 -71.26982116699219f
#define COS_0 0.9999999403953552f
#define COS_2 -19.739179611206055f
#define COS_4 64.9352798461914f
#define COS_6 -85.260009765625f
#define COS_8 56.41584014892578f

static inline void sincos_turns(float u, float *sin_out, float *cos_out) {
    const int far = fabsf(u) > 0.25f;
    const float v = (far ? copysignf(0.5f, u) : 0.0f) - u, w = v * v;
    const float s = v * (SIN_1 + w * (SIN_3 + w * (SIN_5 + w * SIN_7)));
    const float c = COS_0 + w * (COS_2 + w * (COS_4 + w * (COS_6 + w * COS_8)));
    *sin_out = far ? s : -s;                 /* h = 0: (sin, cos)(2 pi u) = (-s, c); h = +-1/2: (s, -c) */
    *cos_out = far ? -c : c;
}

/* A few vector operations on VW float lanes: 16 with AVX-512, 8 with AVX2 (the geometry passes are
 * written once over these). Masks are __mmask16 or all-ones lanes. */
#if defined(__AVX512F__)
#define VW 16
typedef __m512 vf;
typedef __mmask16 vmask;
#define v_set(x) _mm512_set1_ps(x)
#define v_load(p) _mm512_loadu_ps(p)
#define v_store(p, x) _mm512_storeu_ps(p, x)
#define v_add _mm512_add_ps
#define v_sub _mm512_sub_ps
#define v_mul _mm512_mul_ps
#define v_fma _mm512_fmadd_ps
#define v_fnma _mm512_fnmadd_ps
#define v_max _mm512_max_ps
#define v_and(a, b) _mm512_castsi512_ps(_mm512_and_si512(_mm512_castps_si512(a), _mm512_castps_si512(b)))
#define v_or(a, b) _mm512_castsi512_ps(_mm512_or_si512(_mm512_castps_si512(a), _mm512_castps_si512(b)))
#define v_xor(a, b) _mm512_castsi512_ps(_mm512_xor_si512(_mm512_castps_si512(a), _mm512_castps_si512(b)))
#define v_andnot(a, b) _mm512_castsi512_ps(_mm512_andnot_si512(_mm512_castps_si512(a), _mm512_castps_si512(b)))
#define v_floor(x) _mm512_roundscale_ps(x, _MM_FROUND_TO_NEG_INF | _MM_FROUND_NO_EXC)
#define v_rint(x) _mm512_roundscale_ps(x, _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC)
#define v_le(a, b) _mm512_cmp_ps_mask(a, b, _CMP_LE_OQ)
#define v_gt(a, b) _mm512_cmp_ps_mask(a, b, _CMP_GT_OQ)
#define v_keep(m, x) _mm512_maskz_mov_ps(m, x)                       /* x where m, else 0 */
#define v_mand(a, b) ((vmask)((a) & (b)))
#define v_store_int(p, x) _mm512_storeu_si512((void *)(p), _mm512_cvttps_epi32(x))
#define v_rsqrt(x) _mm512_rsqrt14_ps(x)
#elif RPM_AVX2
#define VW 8
typedef __m256 vf;
typedef __m256 vmask;
#define v_set(x) _mm256_set1_ps(x)
#define v_load(p) _mm256_loadu_ps(p)
#define v_store(p, x) _mm256_storeu_ps(p, x)
#define v_add _mm256_add_ps
#define v_sub _mm256_sub_ps
#define v_mul _mm256_mul_ps
#define v_fma _mm256_fmadd_ps
#define v_fnma _mm256_fnmadd_ps
#define v_max _mm256_max_ps
#define v_and _mm256_and_ps
#define v_or _mm256_or_ps
#define v_xor _mm256_xor_ps
#define v_andnot _mm256_andnot_ps
#define v_floor(x) _mm256_round_ps(x, _MM_FROUND_TO_NEG_INF | _MM_FROUND_NO_EXC)
#define v_rint(x) _mm256_round_ps(x, _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC)
#define v_le(a, b) _mm256_cmp_ps(a, b, _CMP_LE_OQ)
#define v_gt(a, b) _mm256_cmp_ps(a, b, _CMP_GT_OQ)
#define v_keep(m, x) _mm256_and_ps(m, x)
#define v_mand _mm256_and_ps
#define v_store_int(p, x) _mm256_storeu_si256((__m256i *)(p), _mm256_cvttps_epi32(x))
#endif

#ifdef VW
/* sqrt(x) for x >= 0: with AVX-512 a 14-bit reciprocal square root and one Newton step (about 2 ulp),
 * where the square-root unit would be the kernels' bottleneck; with AVX2 the exact vsqrtps. */
static inline vf v_sqrt(vf x) {
#ifdef v_rsqrt
    x = v_max(x, v_set(1e-30f));                                /* rsqrt(0) = inf would give 0 * inf */
    const vf y = v_rsqrt(x);
    const vf r = v_mul(x, y);                                   /* sqrt(x) (1 + e), |e| < 2^-14 */
    return v_fma(r, v_fnma(v_mul(r, y), v_set(0.5f), v_set(0.5f)), r);    /* r (3 - x y^2) / 2 */
#else
    return _mm256_sqrt_ps(x);
#endif
}

/* sincos_turns on VW lanes. */
static inline void v_sincos_turns(vf u, vf *sin_out, vf *cos_out) {
    const vf sign = v_set(-0.0f);
    const vmask far = v_gt(v_andnot(sign, u), v_set(0.25f));
    const vf v = v_sub(v_keep(far, v_or(v_set(0.5f), v_and(sign, u))), u), w = v_mul(v, v);
    vf s = v_fma(w, v_set(SIN_7), v_set(SIN_5));
    s = v_fma(w, s, v_set(SIN_3));
    s = v_mul(v, v_fma(w, s, v_set(SIN_1)));
    vf c = v_fma(w, v_set(COS_8), v_set(COS_6));
    c = v_fma(w, c, v_set(COS_4));
    c = v_fma(w, c, v_set(COS_2));
    c = v_fma(w, c, v_set(COS_0));
    const vf flip = v_keep(far, sign);
    *sin_out = v_xor(s, v_xor(flip, sign));
    *cos_out = v_xor(c, flip);
}

#endif

#endif
