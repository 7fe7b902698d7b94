/* The range FFT (rpm_ros/radar/range_fft.py): preparation and centring, and the fused one-pass FFT.
 *
 * rpm_range_prep: for rows [r_begin, r_end) of x (rows, n), out[r, :n] = (x[r] - mean(x[r])) w g[r % p] and
 * out[r, n:m] = 0 (the zero padding of the FFT); g: one gain per row of a period of p rows (the aperture
 * taper, per TX slot and RX; p = 1 and g = {1} without). rpm_rows_times: x[r, :] *= ramp for rows
 * [r_begin, r_end) of x (rows, m). Complex values interleaved (re, im) in float32. */
#include "simd.h"

/* o[:2 n] = (xr - mean(xr)) w gain for one row of n complex samples (the mean summed in double). */
static void prepare_row(const float *xr, int64_t n, const float *w, float gain, float *o) {
    double sr = 0.0, si = 0.0;
    int64_t j = 0;
#if RPM_AVX2
    __m256d acc[4] = {_mm256_setzero_pd(), _mm256_setzero_pd(), _mm256_setzero_pd(), _mm256_setzero_pd()};
    for (; j + 8 <= n; j += 8)                    /* (re, im, re, im), four sums apart: no chain of additions */
        for (int q = 0; q < 4; q++) acc[q] = _mm256_add_pd(acc[q], _mm256_cvtps_pd(_mm_loadu_ps(xr + 2 * j + 4 * q)));
    for (; j + 2 <= n; j += 2) acc[0] = _mm256_add_pd(acc[0], _mm256_cvtps_pd(_mm_loadu_ps(xr + 2 * j)));
    double sums[4];
    _mm256_storeu_pd(sums, _mm256_add_pd(_mm256_add_pd(acc[0], acc[1]), _mm256_add_pd(acc[2], acc[3])));
    sr = sums[0] + sums[2];
    si = sums[1] + sums[3];
#endif
    for (; j < n; j++) { sr += xr[2 * j]; si += xr[2 * j + 1]; }
    const float mr = (float)(sr / (double)n), mi = (float)(si / (double)n);
    j = 0;
#if RPM_AVX2
    const __m256 mean = _mm256_setr_ps(mr, mi, mr, mi, mr, mi, mr, mi), gr = _mm256_set1_ps(gain);
    for (; j + 4 <= n; j += 4) {                  /* w[j] twice per complex sample */
        const __m128 w4 = _mm_loadu_ps(w + j);
        const __m256 ww = _mm256_setr_m128(_mm_unpacklo_ps(w4, w4), _mm_unpackhi_ps(w4, w4));
        _mm256_storeu_ps(o + 2 * j, _mm256_mul_ps(_mm256_sub_ps(_mm256_loadu_ps(xr + 2 * j), mean),
                                                  _mm256_mul_ps(ww, gr)));
    }
#endif
    for (; j < n; j++) {
        const float wj = w[j] * gain;
        o[2 * j] = (xr[2 * j] - mr) * wj;
        o[2 * j + 1] = (xr[2 * j + 1] - mi) * wj;
    }
}

void rpm_range_prep(const float *x, int64_t r_begin, int64_t r_end, int64_t n, int64_t m, const float *w,
                    const float *g, int64_t p, float *out) {
    for (int64_t r = r_begin; r < r_end; r++) {
        float *o = out + 2 * r * m;
        prepare_row(x + 2 * r * n, n, w, g[r % p], o);
        for (int64_t j = 2 * n; j < 2 * m; j++) o[j] = 0.0f;
    }
}

/* rpm_range_fft: rpm_range_prep, the FFT of each row and rpm_rows_times in one pass, a block of rows at a time:
 * the rows' prepared samples are transposed into planes (one vector holds a sample of each row of the block), in
 * bit-reversed order, and transformed by radix-2 butterflies, two stages at a time, on whole vectors (twiddles
 * tw: (m / 2, 2), exp(-j 2 pi k / m)); the spectra are centred (ramp, (m, 2)) and transposed back. Blocks of
 * sixteen rows with AVX-512 (two halves of eight transposed apart), else eight (AVX2). m a power of two,
 * 8 <= m <= FFT_MAX.
 * Rows [r_begin, r_end) of x (rows, n) into out (rows, keep): the first keep bins of each row's m (keep a
 * multiple of 4: the bins a caller reads; m: the whole spectrum); x complex float32, or int16 I/Q pairs where
 * iq16 is nonzero (a recorded frame as it comes, converted row by row in L1); the last rows of a block that pass r_end
 * are read as zeros and not written. Returns 0, or -1 where this build or m cannot (the caller then takes
 * rpm_range_prep, a library FFT and rpm_rows_times). */
#include "fft8.h"

#if RPM_AVX2
#ifdef __AVX512F__
#define BLOCK 16
#else
#define BLOCK 8
#endif

/* prepared[i] = row r0 + i mean-removed, windowed and scaled by its gain, for i < rows; zeros up to BLOCK. */
static void prepare_block(const void *x, int64_t iq16, int64_t r0, int rows, int64_t n, const float *w,
                          const float *g, int64_t p, float (*prepared)[2 * FFT_MAX]) {
    for (int i = 0; i < BLOCK; i++) {
        float *o = prepared[i];
        if (i >= rows) { for (int64_t j = 0; j < 2 * n; j++) o[j] = 0.0f; continue; }
        if (iq16) {                              /* int16 I/Q: to float in place first */
            iq16_row((const int16_t *)x + 2 * (r0 + i) * n, n, o);
            prepare_row(o, n, w, g[(r0 + i) % p], o);
        } else {
            prepare_row((const float *)x + 2 * (r0 + i) * n, n, w, g[(r0 + i) % p], o);
        }
    }
}

/* v[2 q] = Re of sample j + q of the eight rows prepared[0..7], v[2 q + 1] = Im (q < 4). */
static inline void sample_planes8(float (*prepared)[2 * FFT_MAX], int64_t j, __m256 v[8]) {
    for (int i = 0; i < 8; i++) v[i] = _mm256_loadu_ps(prepared[i] + 2 * j);
    transpose8(v);
}

/* v[2 q], v[2 q + 1] (q < 4): the centred Re and Im planes of bins k + q; transposed in place into v[i] = row
 * i's (re, im) of bins k..k+3. */
static inline void centred_rows8(__m256 v[8], const float *ramp, int64_t k) {
    for (int q = 0; q < 4; q++) {
        const __m256 cr = _mm256_set1_ps(ramp[2 * (k + q)]), ci = _mm256_set1_ps(ramp[2 * (k + q) + 1]);
        const __m256 r = v[2 * q], im = v[2 * q + 1];
        v[2 * q] = _mm256_fmsub_ps(r, cr, _mm256_mul_ps(im, ci));
        v[2 * q + 1] = _mm256_fmadd_ps(r, ci, _mm256_mul_ps(im, cr));
    }
    transpose8(v);
}

/* A block's planes: to_planes puts n prepared samples of the block's rows into re, im in bit-reversed order;
 * fft_block transforms them; from_planes centres the first `keep` bins (keep % 4 == 0) and writes them as the
 * first `rows` rows of out (rows of keep complex values). */
#ifdef __AVX512F__
typedef __m512 block_vec;
#define fft_block fft_planes16
static inline void to_planes(float (*prepared)[2 * FFT_MAX], int64_t n, const int32_t *rev, __m512 *re, __m512 *im) {
    for (int64_t j = 0; j < n; j += 4) {          /* four samples of the sixteen rows, eight rows at a time */
        __m256 lo[8], hi[8];
        sample_planes8(prepared, j, lo);
        sample_planes8(prepared + 8, j, hi);
        for (int q = 0; q < 4; q++) {
            re[rev[j + q]] = _mm512_insertf32x8(_mm512_castps256_ps512(lo[2 * q]), hi[2 * q], 1);
            im[rev[j + q]] = _mm512_insertf32x8(_mm512_castps256_ps512(lo[2 * q + 1]), hi[2 * q + 1], 1);
        }
    }
}
static inline void from_planes(const __m512 *re, const __m512 *im, int64_t keep, const float *ramp, int rows,
                               float *out) {
    for (int64_t k = 0; k < keep; k += 4) {       /* a half of eight rows at a time */
        __m256 lo[8], hi[8];
        for (int q = 0; q < 4; q++) {
            lo[2 * q] = _mm512_castps512_ps256(re[k + q]);
            lo[2 * q + 1] = _mm512_castps512_ps256(im[k + q]);
            hi[2 * q] = _mm256_castpd_ps(_mm512_extractf64x4_pd(_mm512_castps_pd(re[k + q]), 1));
            hi[2 * q + 1] = _mm256_castpd_ps(_mm512_extractf64x4_pd(_mm512_castps_pd(im[k + q]), 1));
        }
        centred_rows8(lo, ramp, k);
        centred_rows8(hi, ramp, k);
        for (int i = 0; i < rows; i++) _mm256_storeu_ps(out + 2 * (i * keep + k), i < 8 ? lo[i] : hi[i - 8]);
    }
}
#else
typedef __m256 block_vec;
#define fft_block fft_planes8
static inline void to_planes(float (*prepared)[2 * FFT_MAX], int64_t n, const int32_t *rev, __m256 *re, __m256 *im) {
    for (int64_t j = 0; j < n; j += 4) {          /* four samples of the eight rows */
        __m256 v[8];
        sample_planes8(prepared, j, v);
        for (int q = 0; q < 4; q++) { re[rev[j + q]] = v[2 * q]; im[rev[j + q]] = v[2 * q + 1]; }
    }
}
static inline void from_planes(const __m256 *re, const __m256 *im, int64_t keep, const float *ramp, int rows,
                               float *out) {
    for (int64_t k = 0; k < keep; k += 4) {
        __m256 v[8];
        for (int q = 0; q < 4; q++) { v[2 * q] = re[k + q]; v[2 * q + 1] = im[k + q]; }
        centred_rows8(v, ramp, k);
        for (int i = 0; i < rows; i++) _mm256_storeu_ps(out + 2 * (i * keep + k), v[i]);
    }
}
#endif
#endif

int rpm_range_fft(const void *x, int64_t iq16, int64_t r_begin, int64_t r_end, int64_t n, int64_t m,
                  int64_t keep, const float *w, const float *g, int64_t p, const float *tw, const float *ramp,
                  float *out) {
#if RPM_AVX2
    if (m < 8 || m > FFT_MAX || (m & (m - 1)) || n > m || n % 4 || keep < 4 || keep > m || keep % 4) return -1;
    static _Thread_local float prepared[BLOCK][2 * FFT_MAX];
    static _Thread_local block_vec re[FFT_MAX], im[FFT_MAX];
    const block_vec zero = {0};
    int32_t rev[FFT_MAX];                          /* bit-reversed sample order */
    bit_reversal(rev, m);
    for (int64_t r0 = r_begin; r0 < r_end; r0 += BLOCK) {
        const int rows = (int)(r_end - r0 < BLOCK ? r_end - r0 : BLOCK);
        prepare_block(x, iq16, r0, rows, n, w, g, p, prepared);
        for (int64_t j = n; j < m; j++) re[rev[j]] = im[rev[j]] = zero;    /* the zero padding */
        to_planes(prepared, n, rev, re, im);
        fft_block(re, im, m, tw);
        from_planes(re, im, keep, ramp, rows, out + 2 * r0 * keep);
    }
    return 0;
#else
    (void)x; (void)iq16; (void)r_begin; (void)r_end; (void)n; (void)m; (void)keep; (void)w; (void)g; (void)p; (void)tw;
    (void)ramp; (void)out;
    return -1;
#endif
}

/* rpm_range_fft_chips: rpm_range_fft reading a frame where its chips recorded it (rpm_ros/radar/chip_frame.py): chip
 * k's samples (loops, slots, samples, 4 RX, I/Q) int16 at chips[k], row (loop, slot, rx) being chip rx / 4's RX
 * rx % 4. A block of rows is then the RX of CHIPS chips for one (loop, slot) (sixteen rows, four chips, with
 * AVX-512; eight, two chips, with AVX2), and sample j of all of them is one 16-byte run per chip: their I and Q
 * are the block's planes of sample j as they are loaded, without a copy of the frame or a transpose. The same
 * arithmetic as rpm_range_fft on the int16, lane for lane (the same spectrum bit for bit). Needs a whole number of
 * blocks per chirp (n_chips a multiple of CHIPS); rows [r_begin, r_end) in whole blocks. Returns 0, or -1 where it
 * cannot (the caller then copies the frame out and takes rpm_range_fft). */
#if RPM_AVX2 && defined(__AVX512F__) && defined(__AVX512BW__)
#define CHIPS 4
/* The means (float)(sum / n) of sixteen rows' int32 sums, as prepare_row rounds them. */
static inline __m512 row_means(__m512i s, __m512d nd) {
    const __m256 lo = _mm512_cvtpd_ps(_mm512_div_pd(_mm512_cvtepi32_pd(_mm512_castsi512_si256(s)), nd));
    const __m256 hi = _mm512_cvtpd_ps(_mm512_div_pd(_mm512_cvtepi32_pd(_mm512_extracti64x4_epi64(s, 1)), nd));
    return _mm512_insertf32x8(_mm512_castps256_ps512(lo), hi, 1);
}
/* re[rev[j]], im[rev[j]] (j < n): sample j of the sixteen RX of chips[0..3] at (loop, slot) ls, mean-removed,
 * windowed and scaled by the rows' gains g, as prepare_row does each row. */
static void chip_planes(const int16_t *const *chips, int64_t ls, int64_t n, const float *w, const float *g,
                        const int32_t *rev, __m512 *re, __m512 *im) {
    const __m512i split = _mm512_set_epi16(31, 29, 27, 25, 23, 21, 19, 17, 15, 13, 11, 9, 7, 5, 3, 1,
                                           30, 28, 26, 24, 22, 20, 18, 16, 14, 12, 10, 8, 6, 4, 2, 0);
    const int16_t *c0 = chips[0] + 8 * ls * n, *c1 = chips[1] + 8 * ls * n;
    const int16_t *c2 = chips[2] + 8 * ls * n, *c3 = chips[3] + 8 * ls * n;
    __m512i si = _mm512_setzero_si512(), sq = _mm512_setzero_si512();   /* exact: |sum| < 2^31 */
    for (int64_t j = 0; j < n; j++) {
        __m512i v = _mm512_castsi128_si512(_mm_loadu_si128((const __m128i *)(c0 + 8 * j)));
        v = _mm512_inserti32x4(v, _mm_loadu_si128((const __m128i *)(c1 + 8 * j)), 1);
        v = _mm512_inserti32x4(v, _mm_loadu_si128((const __m128i *)(c2 + 8 * j)), 2);
        v = _mm512_inserti32x4(v, _mm_loadu_si128((const __m128i *)(c3 + 8 * j)), 3);
        v = _mm512_permutexvar_epi16(split, v);   /* the sixteen I, then the sixteen Q */
        const __m512i i32 = _mm512_cvtepi16_epi32(_mm512_castsi512_si256(v));
        const __m512i q32 = _mm512_cvtepi16_epi32(_mm512_extracti64x4_epi64(v, 1));
        si = _mm512_add_epi32(si, i32);
        sq = _mm512_add_epi32(sq, q32);
        re[rev[j]] = _mm512_cvtepi32_ps(i32);
        im[rev[j]] = _mm512_cvtepi32_ps(q32);
    }
    const __m512d nd = _mm512_set1_pd((double)n);
    const __m512 mr = row_means(si, nd), mi = row_means(sq, nd), gv = _mm512_loadu_ps(g);
    for (int64_t j = 0; j < n; j++) {
        const __m512 ww = _mm512_mul_ps(_mm512_set1_ps(w[j]), gv);
        re[rev[j]] = _mm512_mul_ps(_mm512_sub_ps(re[rev[j]], mr), ww);
        im[rev[j]] = _mm512_mul_ps(_mm512_sub_ps(im[rev[j]], mi), ww);
    }
}
#elif RPM_AVX2 && !defined(__AVX512F__)
#define CHIPS 2
static inline __m256 row_means(__m256i s, __m256d nd) {
    const __m128 lo = _mm256_cvtpd_ps(_mm256_div_pd(_mm256_cvtepi32_pd(_mm256_castsi256_si128(s)), nd));
    const __m128 hi = _mm256_cvtpd_ps(_mm256_div_pd(_mm256_cvtepi32_pd(_mm256_extracti128_si256(s, 1)), nd));
    return _mm256_set_m128(hi, lo);
}
/* chip_planes for eight rows: the RX of chips[0] and chips[1]. */
static void chip_planes(const int16_t *const *chips, int64_t ls, int64_t n, const float *w, const float *g,
                        const int32_t *rev, __m256 *re, __m256 *im) {
    /* in each 16-byte lane: the four I, then the four Q */
    const __m256i split = _mm256_setr_epi8(0, 1, 4, 5, 8, 9, 12, 13, 2, 3, 6, 7, 10, 11, 14, 15,
                                           0, 1, 4, 5, 8, 9, 12, 13, 2, 3, 6, 7, 10, 11, 14, 15);
    const int16_t *c0 = chips[0] + 8 * ls * n, *c1 = chips[1] + 8 * ls * n;
    __m256i si = _mm256_setzero_si256(), sq = _mm256_setzero_si256();
    for (int64_t j = 0; j < n; j++) {
        __m256i v = _mm256_set_m128i(_mm_loadu_si128((const __m128i *)(c1 + 8 * j)),
                                     _mm_loadu_si128((const __m128i *)(c0 + 8 * j)));
        v = _mm256_permute4x64_epi64(_mm256_shuffle_epi8(v, split), 0xD8);   /* I0..7, then Q0..7 */
        const __m256i i32 = _mm256_cvtepi16_epi32(_mm256_castsi256_si128(v));
        const __m256i q32 = _mm256_cvtepi16_epi32(_mm256_extracti128_si256(v, 1));
        si = _mm256_add_epi32(si, i32);
        sq = _mm256_add_epi32(sq, q32);
        re[rev[j]] = _mm256_cvtepi32_ps(i32);
        im[rev[j]] = _mm256_cvtepi32_ps(q32);
    }
    const __m256d nd = _mm256_set1_pd((double)n);
    const __m256 mr = row_means(si, nd), mi = row_means(sq, nd), gv = _mm256_loadu_ps(g);
    for (int64_t j = 0; j < n; j++) {
        const __m256 ww = _mm256_mul_ps(_mm256_set1_ps(w[j]), gv);
        re[rev[j]] = _mm256_mul_ps(_mm256_sub_ps(re[rev[j]], mr), ww);
        im[rev[j]] = _mm256_mul_ps(_mm256_sub_ps(im[rev[j]], mi), ww);
    }
}
#endif

int rpm_range_fft_chips(const int16_t *const *chips, int64_t n_chips, int64_t r_begin, int64_t r_end, int64_t n,
                        int64_t m, int64_t keep, const float *w, const float *g, int64_t p, const float *tw,
                        const float *ramp, float *out) {
#ifdef CHIPS
    if (n_chips < CHIPS || n_chips % CHIPS || r_begin % BLOCK || r_end % BLOCK || m < 8 || m > FFT_MAX ||
        (m & (m - 1)) || n > m || n % 4 || keep < 4 || keep > m || keep % 4)
        return -1;
    static _Thread_local block_vec re[FFT_MAX], im[FFT_MAX];
    const block_vec zero = {0};
    const int64_t per_chirp = n_chips / CHIPS;     /* blocks per (loop, slot) */
    int32_t rev[FFT_MAX];
    bit_reversal(rev, m);
    for (int64_t r0 = r_begin; r0 < r_end; r0 += BLOCK) {
        const int64_t block = r0 / BLOCK;
        float gains[BLOCK];
        for (int i = 0; i < BLOCK; i++) gains[i] = g[(r0 + i) % p];
        for (int64_t j = n; j < m; j++) re[rev[j]] = im[rev[j]] = zero;    /* the zero padding */
        chip_planes(chips + CHIPS * (block % per_chirp), block / per_chirp, n, w, gains, rev, re, im);
        fft_block(re, im, m, tw);
        from_planes(re, im, keep, ramp, BLOCK, out + 2 * r0 * keep);
    }
    return 0;
#else
    (void)chips; (void)n_chips; (void)r_begin; (void)r_end; (void)n; (void)m; (void)keep; (void)w; (void)g; (void)p;
    (void)tw; (void)ramp; (void)out;
    return -1;
#endif
}

/* The rows a block of rpm_range_fft takes: 16 with AVX-512, 8 with AVX2, 0 where it cannot run. */
int64_t rpm_range_fft_block(void) {
#if RPM_AVX2
    return BLOCK;
#else
    return 0;
#endif
}

void rpm_rows_times(float *x, int64_t r_begin, int64_t r_end, int64_t m, const float *ramp) {
    for (int64_t r = r_begin; r < r_end; r++) {
        float *xr = x + 2 * r * m;
        for (int64_t k = 0; k < m; k++) {
            const float a = xr[2 * k], b = xr[2 * k + 1], c = ramp[2 * k], d = ramp[2 * k + 1];
            xr[2 * k] = a * c - b * d;
            xr[2 * k + 1] = a * d + b * c;
        }
    }
}
