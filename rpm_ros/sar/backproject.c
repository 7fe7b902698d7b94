/* Exact back-projection on the CPU (method.md section 2, step 2), written for the compiler's vectoriser.
 *
 * Same arithmetic as rpm_ros/sar/kernels.py::_kernel, in frame-local float32 coordinates:
 *   d = (|p_tx - q| + |p_rx - q|) / 2                      bistatic range [m]
 *   k = d * inv_bin, i0 = floor(k), f = k - i0             fractional bin of the range spectrum
 *   s = S[c, i0] + f (S[c, i0 + 1] - S[c, i0])             linear interpolation (0 past the last bin pair)
 *   u = t - rint(t), t = d * turns_per_m                   phase in turns, reduced to [-1/2, 1/2]
 *   M[q] += s * exp(-j 2 pi u)
 *
 * Cells are processed in tiles of TILE; inside a tile the chirp-channels are the outer loop. Pass 1 is
 * pure arithmetic over the tile (two square roots and a polynomial sine/cosine of u: it vectorises);
 * pass 2 gathers the spectrum and accumulates. A tile's accumulators and one spectrum row stay in L1.
 * Each channel block's float sums are added to double accumulators, so the error does not grow with
 * the number of chirp-channels.
 */
#include <math.h>
#include <stdint.h>
#ifdef __AVX2__
#include <immintrin.h>
#endif

#define TILE 256
#define CHANNEL_BLOCK 512

/* sin(2 pi v), cos(2 pi v) for |v| <= 1/4 (Taylor to x^11 / x^12: error below 3e-8 of full scale). */
static inline void sincos_quarter(float v, float *s, float *c) {
    const float x = 6.28318530717958647692f * v;
    const float x2 = x * x;
    *s = x * (1.0f + x2 * (-1.6666667163e-1f + x2 * (8.3333337680e-3f + x2 * (-1.9841270114e-4f
             + x2 * (2.7557318845e-6f + x2 * (-2.5052108385e-8f))))));
    *c = 1.0f + x2 * (-0.5f + x2 * (4.1666667908e-2f + x2 * (-1.3888889225e-3f + x2 * (2.4801587642e-5f
             + x2 * (-2.7557319225e-7f + x2 * 2.0876756988e-9f)))));
}

/* Pass 2 for one chirp-channel: acc[2j], acc[2j+1] += S(idx[j] + frac[j]) * (cs[j] - i sn[j]). */
static inline void accumulate(const float *row, const int32_t *idx, const float *frac, const float *cs,
                              const float *sn, float *acc, int n) {
    int j = 0;
#ifdef __AVX2__
    /* four cells at a time: each complex bin pair is one 64-bit gather lane, (re, im) interleaved */
    const __m256i pairs = _mm256_setr_epi32(0, 0, 1, 1, 2, 2, 3, 3);
    for (; j + 4 <= n; j += 4) {
        const __m128i vi = _mm_loadu_si128((const __m128i *)(idx + j));
        const __m256 a = _mm256_castpd_ps(_mm256_i32gather_pd((const double *)row, vi, 8));
        const __m256 b = _mm256_castpd_ps(_mm256_i32gather_pd((const double *)row + 1, vi, 8));
        const __m256 f = _mm256_permutevar8x32_ps(_mm256_castps128_ps256(_mm_loadu_ps(frac + j)), pairs);
        const __m256 co = _mm256_permutevar8x32_ps(_mm256_castps128_ps256(_mm_loadu_ps(cs + j)), pairs);
        const __m256 si = _mm256_permutevar8x32_ps(_mm256_castps128_ps256(_mm_loadu_ps(sn + j)), pairs);
        const __m256 s = _mm256_fmadd_ps(f, _mm256_sub_ps(b, a), a);               /* (sr, si) */
        const __m256 t = _mm256_mul_ps(_mm256_permute_ps(s, 0xB1), si);           /* (si sn, sr sn) */
        const __m256 r = _mm256_fmsubadd_ps(s, co, t);   /* (sr cs + si sn, si cs - sr sn) */
        _mm256_storeu_ps(acc + 2 * j, _mm256_add_ps(_mm256_loadu_ps(acc + 2 * j), r));
    }
#endif
    for (; j < n; j++) {
        const float *p = row + 2 * idx[j];
        const float sr = p[0] + frac[j] * (p[2] - p[0]);
        const float si = p[1] + frac[j] * (p[3] - p[1]);
        acc[2 * j] += sr * cs[j] + si * sn[j];
        acc[2 * j + 1] += si * cs[j] - sr * sn[j];
    }
}

/* spec: (C, K, 2) float32 (complex interleaved); tx, rx: (C, 3); cells: (Q, 3); out: (Q, 2) float64,
 * accumulated into (+=) for cells [q_begin, q_end). */
void rpm_backproject(const float *spec, int64_t n_channels, int64_t n_bins, const float *tx, const float *rx,
                     const float *cells, int64_t q_begin, int64_t q_end, float inv_bin, float turns_per_m,
                     double *out) {
    float idxf[TILE], frac[TILE], cs[TILE], sn[TILE], acc[2 * TILE], cx[TILE], cy[TILE], cz[TILE];
    int32_t idx[TILE];
    const float last_pair = (float)(n_bins - 2);
    for (int64_t q0 = q_begin; q0 < q_end; q0 += TILE) {
        const int n = (int)((q_end - q0) < TILE ? (q_end - q0) : TILE);
        for (int j = 0; j < n; j++) {            /* the tile's cells, one array per coordinate */
            cx[j] = cells[3 * (q0 + j)]; cy[j] = cells[3 * (q0 + j) + 1]; cz[j] = cells[3 * (q0 + j) + 2];
        }
        for (int64_t c0 = 0; c0 < n_channels; c0 += CHANNEL_BLOCK) {
            const int64_t c1 = (c0 + CHANNEL_BLOCK < n_channels) ? c0 + CHANNEL_BLOCK : n_channels;
            for (int j = 0; j < 2 * n; j++) acc[j] = 0.0f;
            for (int64_t c = c0; c < c1; c++) {
                const float tx0 = tx[3 * c], tx1 = tx[3 * c + 1], tx2 = tx[3 * c + 2];
                const float rx0 = rx[3 * c], rx1 = rx[3 * c + 1], rx2 = rx[3 * c + 2];
                /* pass 1: geometry, bin and phase (no memory access but the tile's cells) */
                for (int j = 0; j < n; j++) {
                    const float ax = cx[j] - tx0, ay = cy[j] - tx1, az = cz[j] - tx2;
                    const float bx = cx[j] - rx0, by = cy[j] - rx1, bz = cz[j] - rx2;
                    const float d = 0.5f * (sqrtf(ax * ax + ay * ay + az * az) + sqrtf(bx * bx + by * by + bz * bz));
                    const float k = d * inv_bin;
                    const float k0 = floorf(k);
                    const float valid = (k0 <= last_pair) ? 1.0f : 0.0f;
                    idxf[j] = (k0 <= last_pair) ? k0 : 0.0f;
                    frac[j] = k - k0;
                    const float t = d * turns_per_m;
                    const float u = t - rintf(t);                       /* [-1/2, 1/2] */
                    const float h = (u > 0.25f) ? 0.5f : ((u < -0.25f) ? -0.5f : 0.0f);
                    const float v = h - u;                              /* u = h - v, |v| <= 1/4 */
                    float s, co;
                    sincos_quarter(v, &s, &co);
                    /* sin(2 pi (h - v)), cos(2 pi (h - v)): h = 0 gives (-s, co); h = +-1/2 gives (s, -co) */
                    const float sign = (h != 0.0f) ? -1.0f : 1.0f;
                    sn[j] = -sign * s * valid;
                    cs[j] = sign * co * valid;
                }
                for (int j = 0; j < n; j++) idx[j] = (int32_t)idxf[j];
                /* pass 2: gather, interpolate, rotate by exp(-j 2 pi u), accumulate */
                const float *row = spec + 2 * n_bins * c;
                accumulate(row, idx, frac, cs, sn, acc, n);
            }
            for (int j = 0; j < 2 * n; j++) out[2 * q0 + j] += acc[j];
        }
    }
}
