/* Eight complex sequences at a time in AVX2 vectors: transposes, butterflies and the radix-2 FFT shared by
 * the range FFT (range_fft.c) and the grouped kernel's slow-time FFT (grouped.c). */
#ifndef RPM_FFT8_H
#define RPM_FFT8_H
#include "simd.h"

#define FFT_MAX 1024
#if RPM_AVX2
/* 8 x 8 floats transposed in registers: r[i] lane j becomes r[j] lane i. */
static inline void transpose8(__m256 r[8]) {
    const __m256 t0 = _mm256_unpacklo_ps(r[0], r[1]), t1 = _mm256_unpackhi_ps(r[0], r[1]);
    const __m256 t2 = _mm256_unpacklo_ps(r[2], r[3]), t3 = _mm256_unpackhi_ps(r[2], r[3]);
    const __m256 t4 = _mm256_unpacklo_ps(r[4], r[5]), t5 = _mm256_unpackhi_ps(r[4], r[5]);
    const __m256 t6 = _mm256_unpacklo_ps(r[6], r[7]), t7 = _mm256_unpackhi_ps(r[6], r[7]);
    const __m256 u0 = _mm256_shuffle_ps(t0, t2, 0x44), u1 = _mm256_shuffle_ps(t0, t2, 0xEE);
    const __m256 u2 = _mm256_shuffle_ps(t1, t3, 0x44), u3 = _mm256_shuffle_ps(t1, t3, 0xEE);
    const __m256 u4 = _mm256_shuffle_ps(t4, t6, 0x44), u5 = _mm256_shuffle_ps(t4, t6, 0xEE);
    const __m256 u6 = _mm256_shuffle_ps(t5, t7, 0x44), u7 = _mm256_shuffle_ps(t5, t7, 0xEE);
    r[0] = _mm256_permute2f128_ps(u0, u4, 0x20); r[1] = _mm256_permute2f128_ps(u1, u5, 0x20);
    r[2] = _mm256_permute2f128_ps(u2, u6, 0x20); r[3] = _mm256_permute2f128_ps(u3, u7, 0x20);
    r[4] = _mm256_permute2f128_ps(u0, u4, 0x31); r[5] = _mm256_permute2f128_ps(u1, u5, 0x31);
    r[6] = _mm256_permute2f128_ps(u2, u6, 0x31); r[7] = _mm256_permute2f128_ps(u3, u7, 0x31);
}
/* (r, i) *= (wr + j wi) on eight lanes. */
static inline void cmul_by(__m256 *r, __m256 *i, float wr, float wi) {
    const __m256 cr = _mm256_set1_ps(wr), ci = _mm256_set1_ps(wi);
    const __m256 t = _mm256_fmsub_ps(*r, cr, _mm256_mul_ps(*i, ci));
    *i = _mm256_fmadd_ps(*r, ci, _mm256_mul_ps(*i, cr));
    *r = t;
}
/* (a, b) := (a + b, a - b) on eight lanes of complex values. */
static inline void butterfly(__m256 *ar, __m256 *ai, __m256 *br, __m256 *bi) {
    const __m256 r = *ar, i = *ai;
    *ar = _mm256_add_ps(r, *br); *ai = _mm256_add_ps(i, *bi);
    *br = _mm256_sub_ps(r, *br); *bi = _mm256_sub_ps(i, *bi);
}
/* In place, the FFT of m planes (one vector holds a sample of eight sequences) given in bit-reversed order:
 * the first two radix-2 stages at once (twiddles 1 and -j), then the butterflies with tw[k] = exp(-j 2 pi k / m)
 * two stages at a time (each four values loaded and stored once), the last alone where their number is odd. */
static void fft_planes(__m256 *re, __m256 *im, int64_t m, const float *tw) {
    for (int64_t a = 0; a < m; a += 4) {      /* the first two stages at once: twiddles 1 and -j */
        const __m256 t0r = _mm256_add_ps(re[a], re[a + 1]), t0i = _mm256_add_ps(im[a], im[a + 1]);
        const __m256 t1r = _mm256_sub_ps(re[a], re[a + 1]), t1i = _mm256_sub_ps(im[a], im[a + 1]);
        const __m256 t2r = _mm256_add_ps(re[a + 2], re[a + 3]), t2i = _mm256_add_ps(im[a + 2], im[a + 3]);
        const __m256 t3r = _mm256_sub_ps(re[a + 2], re[a + 3]), t3i = _mm256_sub_ps(im[a + 2], im[a + 3]);
        re[a] = _mm256_add_ps(t0r, t2r); im[a] = _mm256_add_ps(t0i, t2i);
        re[a + 2] = _mm256_sub_ps(t0r, t2r); im[a + 2] = _mm256_sub_ps(t0i, t2i);
        re[a + 1] = _mm256_add_ps(t1r, t3i); im[a + 1] = _mm256_sub_ps(t1i, t3r);    /* t1 + (-j) t3 */
        re[a + 3] = _mm256_sub_ps(t1r, t3i); im[a + 3] = _mm256_add_ps(t1i, t3r);
    }
    int64_t half = 4;
    for (; 4 * half <= m; half *= 4) {              /* two stages at once (half, 2 half): four values in registers */
        const int64_t step = m / (2 * half);
        for (int64_t start = 0; start < m; start += 4 * half)
            for (int64_t k = 0; k < half; k++) {
                const int64_t a0 = start + k, a1 = a0 + half, a2 = a1 + half, a3 = a2 + half;
                __m256 r0 = re[a0], i0 = im[a0], r1 = re[a1], i1 = im[a1];
                __m256 r2 = re[a2], i2 = im[a2], r3 = re[a3], i3 = im[a3];
                cmul_by(&r1, &i1, tw[2 * k * step], tw[2 * k * step + 1]);      /* stage half */
                cmul_by(&r3, &i3, tw[2 * k * step], tw[2 * k * step + 1]);
                butterfly(&r0, &i0, &r1, &i1);
                butterfly(&r2, &i2, &r3, &i3);
                const float wr = tw[k * step], wi = tw[k * step + 1];    /* stage 2 half: exp(-j pi k / 2 half) */
                cmul_by(&r2, &i2, wr, wi);
                cmul_by(&r3, &i3, wi, -wr);                                  /* the twiddle of k + half: -j times */
                butterfly(&r0, &i0, &r2, &i2);
                butterfly(&r1, &i1, &r3, &i3);
                re[a0] = r0; im[a0] = i0; re[a1] = r1; im[a1] = i1;
                re[a2] = r2; im[a2] = i2; re[a3] = r3; im[a3] = i3;
            }
    }
    if (half < m) {                                 /* an odd number of stages: the last alone */
        for (int64_t k = 0; k < half; k++) {
            __m256 ra = re[k], ia = im[k], rb = re[k + half], ib = im[k + half];
            cmul_by(&rb, &ib, tw[2 * k], tw[2 * k + 1]);
            butterfly(&ra, &ia, &rb, &ib);
            re[k] = ra; im[k] = ia; re[k + half] = rb; im[k + half] = ib;
        }
    }
}

/* rev[j]: j with its low `bits` bits reversed, log2 m bits. */
static void bit_reversal(int32_t *rev, int64_t m) {
    int bits = 0;
    while ((1 << bits) < m) bits++;
    for (int64_t j = 0; j < m; j++) {
        int64_t b = 0;
        for (int k = 0; k < bits; k++) b |= ((j >> k) & 1) << (bits - 1 - k);
        rev[j] = (int32_t)b;
    }
}

/* int16 I/Q pairs to float (re, im) pairs: 2 n values, n % 4 == 0. */
static inline void iq16_row(const int16_t *s, int64_t n, float *o) {
    for (int64_t j = 0; j < 2 * n; j += 8)
        _mm256_storeu_ps(o + j, _mm256_cvtepi32_ps(_mm256_cvtepi16_epi32(_mm_loadu_si128((const __m128i *)(s + j)))));
}
#endif

#endif
