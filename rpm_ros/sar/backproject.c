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

/* sin(2 pi v), cos(2 pi v) for |v| <= 1/4 (Taylor to x^11 / x^12: error below 6e-8 of full scale). */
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

/* ---- Grouped back-projection (sar.backend: grouped), the accelerated mode -------------------------------
 *
 * The L loops of each virtual channel v (one TX slot, one RX) are taken in groups of G. Within a group
 * the radar moves on a straight line at constant speed, so a cell's bistatic range grows linearly,
 * d_m = d_mid + (m - (G-1)/2) delta (m = 0..G-1), with d_mid and delta from the exact geometry at the
 * group's first and last loop. The group's contribution to the cell,
 *     sum_m S_m(k(d_m)) exp(-j 2 pi tau d_m)  ~=  exp(-j 2 pi tau d_mid) X(k(d_mid), tau delta),
 *     X(k, nu) = sum_m S_m(k) exp(-j 2 pi nu (m - (G-1)/2))   (the group's centred slow-time DFT),
 * is one bilinear lookup in the group's range-Doppler plane X, tabulated by rpm_group_dft on a grid of
 * nu. Centring the DFT on the group's middle takes the linear phase ramp out of X, so linear
 * interpolation in nu is accurate on a coarse grid. The grid is not folded modulo one turn: for an even
 * group the centred DFT changes sign over one turn. The range is read at the group's middle (within a
 * group the range migrates by a fraction of a bin: 16 loops at 1 m/s move 9 mm, the bin is 30 mm).
 */

/* X[(vg * n_kb + kk) * n_nu + n] = sum_m S[(start[g] + m) * V + v, k_lo + kk] W[g, m, n]
 * for vg = v * n_groups + g in [vg_begin, vg_end). S: (L * V, K, 2) interleaved; W: (n_groups, G_max, 2, n_nu),
 * real and imaginary parts apart (the sums over nu vectorise); X: (n_vg, n_kb, n_nu, 2) interleaved. */
#define MAX_NU 1024
#ifdef __AVX2__
/* Q range bins kk0..kk0+Q-1 of one (v, g): the Doppler points in blocks of 8 stay in registers over the
 * group's loops (4 FMAs per twiddle pair loaded and per spectrum value broadcast). n_nu % 8 == 0. */
static inline void group_dft_bins(const float *col, int64_t stride, int len, const float *w0, int64_t n_nu,
                                  int64_t kk0, const int Q, float *xp) {
    for (int64_t nb = 0; nb < n_nu; nb += 8) {
        __m256 ar[4], ai[4];
        for (int q = 0; q < Q; q++) { ar[q] = _mm256_setzero_ps(); ai[q] = _mm256_setzero_ps(); }
        for (int m = 0; m < len; m++) {
            const float *wr = w0 + 2 * m * n_nu + nb;
            const __m256 vr = _mm256_loadu_ps(wr), vi = _mm256_loadu_ps(wr + n_nu);
            const float *sp = col + m * stride + 2 * kk0;
            for (int q = 0; q < Q; q++) {
                const __m256 sr = _mm256_broadcast_ss(sp + 2 * q), si = _mm256_broadcast_ss(sp + 2 * q + 1);
                ar[q] = _mm256_fnmadd_ps(si, vi, _mm256_fmadd_ps(sr, vr, ar[q]));
                ai[q] = _mm256_fmadd_ps(si, vr, _mm256_fmadd_ps(sr, vi, ai[q]));
            }
        }
        for (int q = 0; q < Q; q++) {                    /* (re, im) interleaved, Doppler points in order */
            const __m256 lo = _mm256_unpacklo_ps(ar[q], ai[q]), hi = _mm256_unpackhi_ps(ar[q], ai[q]);
            float *out = xp + 2 * (kk0 + q) * n_nu + 2 * nb;
            _mm256_storeu_ps(out, _mm256_permute2f128_ps(lo, hi, 0x20));
            _mm256_storeu_ps(out + 8, _mm256_permute2f128_ps(lo, hi, 0x31));
        }
    }
}
#endif

int rpm_group_dft(const float *spec, int64_t n_virtual, int64_t n_bins, const int32_t *group_start,
                  const int32_t *group_len, int64_t n_groups, int64_t g_max, const float *twiddle, int64_t n_nu,
                  int64_t k_lo, int64_t n_kb, int64_t vg_begin, int64_t vg_end, float *x) {
    if (n_nu > MAX_NU) return -1;
#ifdef __AVX2__
    if (n_nu % 8 == 0) {
        for (int64_t vg = vg_begin; vg < vg_end; vg++) {
            const int64_t v = vg / n_groups, g = vg % n_groups;
            const float *col = spec + 2 * (group_start[g] * n_virtual + v) * n_bins + 2 * k_lo;
            const float *w0 = twiddle + 2 * g * g_max * n_nu;
            float *xp = x + 2 * vg * n_kb * n_nu;
            const int64_t stride = 2 * n_virtual * n_bins;     /* one loop further in S */
            int64_t kk = 0;
            for (; kk + 4 <= n_kb; kk += 4) group_dft_bins(col, stride, group_len[g], w0, n_nu, kk, 4, xp);
            for (; kk < n_kb; kk++) group_dft_bins(col, stride, group_len[g], w0, n_nu, kk, 1, xp);
        }
        return 0;
    }
#endif
    float acc_r[MAX_NU], acc_i[MAX_NU];
    for (int64_t vg = vg_begin; vg < vg_end; vg++) {
        const int64_t v = vg / n_groups, g = vg % n_groups;
        float *xp = x + 2 * vg * n_kb * n_nu;
        const float *w0 = twiddle + 2 * g * g_max * n_nu;
        const float *col = spec + 2 * (group_start[g] * n_virtual + v) * n_bins + 2 * k_lo;
        const int64_t stride = 2 * n_virtual * n_bins;     /* one loop further in S */
        for (int64_t kk = 0; kk < n_kb; kk++) {           /* one row of X stays in L1 over the group */
            for (int64_t n = 0; n < n_nu; n++) { acc_r[n] = 0.0f; acc_i[n] = 0.0f; }
            for (int m = 0; m < group_len[g]; m++) {
                const float sr = col[m * stride + 2 * kk], si = col[m * stride + 2 * kk + 1];
                const float *wr = w0 + 2 * m * n_nu, *wi = wr + n_nu;
                for (int64_t n = 0; n < n_nu; n++) {
                    acc_r[n] += sr * wr[n] - si * wi[n];
                    acc_i[n] += sr * wi[n] + si * wr[n];
                }
            }
            float *out = xp + 2 * kk * n_nu;
            for (int64_t n = 0; n < n_nu; n++) { out[2 * n] = acc_r[n]; out[2 * n + 1] = acc_i[n]; }
        }
    }
    return 0;
}

/* acc[2j], acc[2j+1] += X(idx[j] + fn[j] along nu, + fk[j] along range) * (cs[j] - i sn[j]). */
static inline void lookup(const float *plane, int64_t n_nu, const int32_t *idx, const float *fk, const float *fn,
                          const float *cs, const float *sn, float *acc, int n) {
    int j = 0;
#ifdef __AVX2__
    const __m256i pairs = _mm256_setr_epi32(0, 0, 1, 1, 2, 2, 3, 3);
    const double *p00 = (const double *)plane, *p10 = p00 + n_nu;    /* complex values as 64-bit lanes */
    for (; j + 4 <= n; j += 4) {
        const __m128i vi = _mm_loadu_si128((const __m128i *)(idx + j));
        const __m256 a00 = _mm256_castpd_ps(_mm256_i32gather_pd(p00, vi, 8));
        const __m256 a01 = _mm256_castpd_ps(_mm256_i32gather_pd(p00 + 1, vi, 8));
        const __m256 a10 = _mm256_castpd_ps(_mm256_i32gather_pd(p10, vi, 8));
        const __m256 a11 = _mm256_castpd_ps(_mm256_i32gather_pd(p10 + 1, vi, 8));
        const __m256 wn = _mm256_permutevar8x32_ps(_mm256_castps128_ps256(_mm_loadu_ps(fn + j)), pairs);
        const __m256 wk = _mm256_permutevar8x32_ps(_mm256_castps128_ps256(_mm_loadu_ps(fk + j)), pairs);
        const __m256 co = _mm256_permutevar8x32_ps(_mm256_castps128_ps256(_mm_loadu_ps(cs + j)), pairs);
        const __m256 si = _mm256_permutevar8x32_ps(_mm256_castps128_ps256(_mm_loadu_ps(sn + j)), pairs);
        const __m256 r0 = _mm256_fmadd_ps(wn, _mm256_sub_ps(a01, a00), a00);
        const __m256 r1 = _mm256_fmadd_ps(wn, _mm256_sub_ps(a11, a10), a10);
        const __m256 s = _mm256_fmadd_ps(wk, _mm256_sub_ps(r1, r0), r0);                 /* (sr, si) */
        const __m256 t = _mm256_mul_ps(_mm256_permute_ps(s, 0xB1), si);
        const __m256 r = _mm256_fmsubadd_ps(s, co, t);
        _mm256_storeu_ps(acc + 2 * j, _mm256_add_ps(_mm256_loadu_ps(acc + 2 * j), r));
    }
#endif
    for (; j < n; j++) {
        const float *p = plane + 2 * idx[j];          /* (re, im) at nu_n and nu_n+1, range bin k */
        const float *p2 = p + 2 * n_nu;                 /* the same at range bin k + 1 */
        const float a = fn[j], b = fk[j];
        const float r0 = p[0] + a * (p[2] - p[0]), i0 = p[1] + a * (p[3] - p[1]);
        const float r1 = p2[0] + a * (p2[2] - p2[0]), i1 = p2[1] + a * (p2[3] - p2[1]);
        const float sr = r0 + b * (r1 - r0), si = i0 + b * (i1 - i0);
        acc[2 * j] += sr * cs[j] + si * sn[j];
        acc[2 * j + 1] += si * cs[j] - sr * sn[j];
    }
}

/* out[q] += sum over (v, g) of exp(-j 2 pi tau d_mid) X_vg(k(d_mid) - k_lo, (tau delta - nu0) / dnu).
 * ends: (V * n_groups, 4, 3) float32 positions tx_a, rx_a, tx_b, rx_b; inv_span[g] = 1 / (len - 1) (0 if 1). */
void rpm_backproject_grouped(const float *x, int64_t n_vg, int64_t n_groups, int64_t n_kb, int64_t n_nu,
                             const float *ends, const float *inv_span, const float *cells, int64_t q_begin,
                             int64_t q_end, float inv_bin, float turns_per_m, float k_lo, float nu0, float inv_dnu,
                             double *out) {
    float idxf[TILE], fk[TILE], fn[TILE], cs[TILE], sn[TILE], acc[2 * TILE], cx[TILE], cy[TILE], cz[TILE];
    int32_t idx[TILE];
    const float last_k = (float)(n_kb - 2), last_n = (float)(n_nu - 2);
    for (int64_t q0 = q_begin; q0 < q_end; q0 += TILE) {
        const int n = (int)((q_end - q0) < TILE ? (q_end - q0) : TILE);
        for (int j = 0; j < n; j++) {
            cx[j] = cells[3 * (q0 + j)]; cy[j] = cells[3 * (q0 + j) + 1]; cz[j] = cells[3 * (q0 + j) + 2];
        }
        for (int j = 0; j < 2 * n; j++) acc[j] = 0.0f;
        for (int64_t vg = 0; vg < n_vg; vg++) {
            const float *e = ends + 12 * vg;
            const float span = inv_span[vg % n_groups];
            for (int j = 0; j < n; j++) {
                float dd[4];
                for (int a = 0; a < 4; a++) {
                    const float ex = cx[j] - e[3 * a], ey = cy[j] - e[3 * a + 1], ez = cz[j] - e[3 * a + 2];
                    dd[a] = sqrtf(ex * ex + ey * ey + ez * ez);
                }
                const float da = 0.5f * (dd[0] + dd[1]), db = 0.5f * (dd[2] + dd[3]);
                const float k = 0.5f * (da + db) * inv_bin - k_lo;
                const float k0 = floorf(k);
                const float nu = ((db - da) * span * turns_per_m - nu0) * inv_dnu;   /* grid units */
                const float n0 = floorf(nu);
                const float valid = (k0 >= 0.0f && k0 <= last_k && n0 >= 0.0f && n0 <= last_n) ? 1.0f : 0.0f;
                idxf[j] = valid != 0.0f ? k0 * (float)n_nu + n0 : 0.0f;
                fk[j] = k - k0;
                fn[j] = nu - n0;
                const float t = 0.5f * (da + db) * turns_per_m;
                const float u = t - rintf(t);
                const float h = (u > 0.25f) ? 0.5f : ((u < -0.25f) ? -0.5f : 0.0f);
                float s, co;
                sincos_quarter(h - u, &s, &co);
                const float sign = (h != 0.0f) ? -1.0f : 1.0f;
                sn[j] = -sign * s * valid;
                cs[j] = sign * co * valid;
            }
            for (int j = 0; j < n; j++) idx[j] = (int32_t)idxf[j];
            lookup(x + 2 * vg * n_kb * n_nu, n_nu, idx, fk, fn, cs, sn, acc, n);
        }
        for (int j = 0; j < 2 * n; j++) out[2 * q0 + j] += acc[j];
    }
}

/* ---- Range-FFT preparation and centring (rpm_ros/radar/range_fft.py), fused ---------------------------
 *
 * rpm_range_prep: for rows [r_begin, r_end) of x (rows, n), out[r, :n] = (x[r] - mean(x[r])) w and
 * out[r, n:m] = 0 (the zero padding of the FFT). rpm_rows_times: x[r, :] *= ramp for rows [r_begin,
 * r_end) of x (rows, m). Complex values interleaved (re, im) in float32. */
void rpm_range_prep(const float *x, int64_t r_begin, int64_t r_end, int64_t n, int64_t m, const float *w,
                    float *out) {
    for (int64_t r = r_begin; r < r_end; r++) {
        const float *xr = x + 2 * r * n;
        float *o = out + 2 * r * m;
        double sr = 0.0, si = 0.0;
        for (int64_t j = 0; j < n; j++) { sr += xr[2 * j]; si += xr[2 * j + 1]; }
        const float mr = (float)(sr / (double)n), mi = (float)(si / (double)n);
        for (int64_t j = 0; j < n; j++) {
            o[2 * j] = (xr[2 * j] - mr) * w[j];
            o[2 * j + 1] = (xr[2 * j + 1] - mi) * w[j];
        }
        for (int64_t j = 2 * n; j < 2 * m; j++) o[j] = 0.0f;
    }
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

/* int16 I/Q pairs to complex float32 (rpm_ros/radar/capture.py), for a strided 4-D source:
 * dst[a, b, c, n] = (src[a, b, c, n, 0], src[a, b, c, n, 1]). ss: source strides of a, b, c, n in int16
 * elements (I and Q adjacent); ds: destination strides of a, b, c in floats (n contiguous pairs). */
void rpm_iq_to_complex(const int16_t *src, int64_t nb, int64_t nc, int64_t nn, const int64_t *ss, float *dst,
                       const int64_t *ds, int64_t a_begin, int64_t a_end) {
    for (int64_t a = a_begin; a < a_end; a++)
        for (int64_t b = 0; b < nb; b++)
            for (int64_t c = 0; c < nc; c++) {
                const int16_t *s = src + a * ss[0] + b * ss[1] + c * ss[2];
                float *d = dst + a * ds[0] + b * ds[1] + c * ds[2];
                for (int64_t n = 0; n < nn; n++) {
                    d[2 * n] = (float)s[n * ss[3]];
                    d[2 * n + 1] = (float)s[n * ss[3] + 1];
                }
            }
}
