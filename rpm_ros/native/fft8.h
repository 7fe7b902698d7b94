/* Eight complex sequences at a time in AVX2 vectors (sixteen in AVX-512 ones): transposes and the radix-2 FFT
 * shared by the range FFT (range_fft.c) and the grouped kernel's slow-time FFT (grouped.c). */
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
/* fft_planes8: the FFT of eight sequences a vector; with AVX-512 fft_planes16, sixteen (fft_planes.h). */
#define FFT_VEC __m256
#define FFT_NAME(x) x##8
#include "fft_planes.h"
#undef FFT_VEC
#undef FFT_NAME
#ifdef __AVX512F__
#define FFT_VEC __m512
#define FFT_NAME(x) x##16
#include "fft_planes.h"
#undef FFT_VEC
#undef FFT_NAME
#endif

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
