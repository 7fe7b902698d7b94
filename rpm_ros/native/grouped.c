/* Grouped back-projection (sar.backend: grouped), the accelerated mode.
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
 * group the range migrates by a fraction of a bin: 16 loops at 1 m/s move 9 mm, a whole 64-loop frame 35 mm;
 * the bin is 30 mm with 2x padding, 59 mm without). A cell so near that its range is not linear over the
 * group gets shorter groups from the caller (rpm_ros/sar/grouped.py, group_sizes); rpm_group_fft tabulates
 * the same X by an FFT for long groups.
 */
#include "fft8.h"
#include "geometry.h"

/* X[(vg * n_kb + kk) * n_nu + n] = sum_m S[(start[g] + m) * V + v, k_lo + kk] W[g, m, n]
 * for vg = v * n_groups + g in [vg_begin, vg_end). S: (L * V, K, 2) interleaved; W: (n_groups, G_max, 2, n_nu),
 * real and imaginary parts apart (the sums over nu vectorise); X: (n_vg, n_kb, n_nu, 2) interleaved. */
#define MAX_NU 1024
#define DFT_MAX_BAND 16384   /* complex values of a group's band copied together (128 KB) */
#if RPM_AVX2
/* Q range bins kk0..kk0+Q-1 of one (v, g): the Doppler points in blocks of 16 (AVX-512) or 8 stay in
 * registers over the group's loops (4 FMAs per twiddle pair loaded and per spectrum value broadcast). n_nu % 8 == 0. */
static inline void group_dft_bins(const float *col, int64_t stride, int len, const float *w0, int64_t n_nu,
                                  int64_t kk0, const int Q, float *xp) {
    int64_t nb = 0;
#ifdef __AVX512F__
    /* blocks of 16 Doppler points in 512-bit registers first */
    const __m512i first = _mm512_setr_epi32(0, 1, 2, 3, 16, 17, 18, 19, 4, 5, 6, 7, 20, 21, 22, 23);
    const __m512i second = _mm512_setr_epi32(8, 9, 10, 11, 24, 25, 26, 27, 12, 13, 14, 15, 28, 29, 30, 31);
    for (; nb + 16 <= n_nu; nb += 16) {
        __m512 ar[4], ai[4];
        for (int q = 0; q < Q; q++) { ar[q] = _mm512_setzero_ps(); ai[q] = _mm512_setzero_ps(); }
        for (int m = 0; m < len; m++) {
            const float *wr = w0 + 2 * m * n_nu + nb;
            const __m512 vr = _mm512_loadu_ps(wr), vi = _mm512_loadu_ps(wr + n_nu);
            const float *sp = col + m * stride + 2 * kk0;
            for (int q = 0; q < Q; q++) {
                const __m512 sr = _mm512_set1_ps(sp[2 * q]), si = _mm512_set1_ps(sp[2 * q + 1]);
                ar[q] = _mm512_fnmadd_ps(si, vi, _mm512_fmadd_ps(sr, vr, ar[q]));
                ai[q] = _mm512_fmadd_ps(si, vr, _mm512_fmadd_ps(sr, vi, ai[q]));
            }
        }
        for (int q = 0; q < Q; q++) {                    /* (re, im) interleaved, Doppler points in order */
            const __m512 lo = _mm512_unpacklo_ps(ar[q], ai[q]), hi = _mm512_unpackhi_ps(ar[q], ai[q]);
            float *out = xp + 2 * (kk0 + q) * n_nu + 2 * nb;
            _mm512_storeu_ps(out, _mm512_permutex2var_ps(lo, first, hi));
            _mm512_storeu_ps(out + 16, _mm512_permutex2var_ps(lo, second, hi));
        }
    }
#endif
    for (; nb < n_nu; nb += 8) {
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

/* The rows of loops start .. start + len - 1 of virtual channel v, bins [k_lo, k_lo + n_kb): copied one after
 * another into this thread's buffer where they fit (the loops' rows lie a frame's channels apart in S, a stride
 * that defeats the prefetcher), else left in place. Returns the first row; *stride: floats from one loop's row
 * to the next. */
static const float *group_band(const float *spec, int64_t n_virtual, int64_t n_bins, int64_t start, int64_t v,
                               int len, int64_t k_lo, int64_t n_kb, int64_t *stride) {
    static _Thread_local float band[2 * DFT_MAX_BAND];
    const float *col = spec + 2 * (start * n_virtual + v) * n_bins + 2 * k_lo;
    *stride = 2 * n_virtual * n_bins;                 /* one loop further in S */
    if (len * n_kb > DFT_MAX_BAND) return col;
    for (int m = 0; m < len; m++) memcpy(band + 2 * m * n_kb, col + m * *stride, 2 * n_kb * sizeof(float));
    *stride = 2 * n_kb;
    return band;
}

int rpm_group_dft(const float *spec, int64_t n_virtual, int64_t n_bins, const int32_t *group_start,
                  const int32_t *group_len, int64_t n_groups, int64_t g_max, const float *twiddle, int64_t n_nu,
                  int64_t k_lo, int64_t n_kb, int64_t vg_begin, int64_t vg_end, float *x) {
    if (n_nu > MAX_NU) return -1;
#if RPM_AVX2
    if (n_nu % 8 == 0) {
        for (int64_t vg = vg_begin; vg < vg_end; vg++) {
            const int64_t v = vg / n_groups, g = vg % n_groups;
            int64_t stride;
            const float *col =
                group_band(spec, n_virtual, n_bins, group_start[g], v, group_len[g], k_lo, n_kb, &stride);
            const float *w0 = twiddle + 2 * g * g_max * n_nu;
            float *xp = x + 2 * vg * n_kb * n_nu;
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
        int64_t stride;
        const float *col = group_band(spec, n_virtual, n_bins, group_start[g], v, group_len[g], k_lo, n_kb, &stride);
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

/* (ar[j], ai[j]) += X(idx[j] + fn[j] along nu, + fk[j] along range) (cs[j] - i sn[j]); the two Doppler
 * neighbours at each of the two range bins are one 16-byte load. */
static inline void lookup(const float *plane, int64_t n_nu, const int32_t *idx, const float *fk, const float *fn,
                          const float *cs, const float *sn, float *ar, float *ai, int n) {
    int j = 0;
#if RPM_AVX2
    for (; j + 8 <= n; j += 8) {
        __m256 r00, i00, r01, i01, r10, i10, r11, i11;
        load_pairs8(plane, idx + j, &r00, &i00, &r01, &i01);
        load_pairs8(plane + 2 * n_nu, idx + j, &r10, &i10, &r11, &i11);
        const __m256 a = _mm256_loadu_ps(fn + j), b = _mm256_loadu_ps(fk + j);
        const __m256 r0 = _mm256_fmadd_ps(a, _mm256_sub_ps(r01, r00), r00);
        const __m256 i0 = _mm256_fmadd_ps(a, _mm256_sub_ps(i01, i00), i00);
        const __m256 r1 = _mm256_fmadd_ps(a, _mm256_sub_ps(r11, r10), r10);
        const __m256 i1 = _mm256_fmadd_ps(a, _mm256_sub_ps(i11, i10), i10);
        rotate_add8(_mm256_fmadd_ps(b, _mm256_sub_ps(r1, r0), r0), _mm256_fmadd_ps(b, _mm256_sub_ps(i1, i0), i0),
                    cs + j, sn + j, ar + j, ai + j);
    }
#endif
    for (; j < n; j++) {
        const float *p = plane + 2 * idx[j];          /* (re, im) at nu_n and nu_n+1, range bin k */
        const float *p2 = p + 2 * n_nu;                 /* the same at range bin k + 1 */
        const float a = fn[j], b = fk[j];
        const float r0 = p[0] + a * (p[2] - p[0]), i0 = p[1] + a * (p[3] - p[1]);
        const float r1 = p2[0] + a * (p2[2] - p2[0]), i1 = p2[1] + a * (p2[3] - p2[1]);
        const float sr = r0 + b * (r1 - r0), si = i0 + b * (i1 - i0);
        ar[j] += sr * cs[j] + si * sn[j];
        ai[j] += si * cs[j] - sr * sn[j];
    }
}

/* (a, b) := ((a + b) ka - ca, (b - a) kb - cb) over the tile's cells: the legs at a group's two ends become
 * their share of the lookup's bin and Doppler point, both affine in the slot. */
static void affine(float *a, float *b, float ka, float kb, float ca, float cb, int n) {
    for (int j = 0; j < n; j++) {
        const float s = a[j] + b[j], d = b[j] - a[j];
        a[j] = s * ka - ca;
        b[j] = d * kb - cb;
    }
}

/* out[q] += sum over (v, g) of exp(-j 2 pi tau d_mid) X_vg(k(d_mid) - k_lo, (tau delta - nu0) / dnu).
 * ends: (V * n_groups, 4, 3) float32 positions tx_a, rx_a, tx_b, rx_b; inv_span[g] = 1 / (len - 1) (0 if 1).
 * The V virtual channels are blocks of n_slots * n_rx, slot-major, the n_rx of a slot sharing its TX; as in
 * rpm_backproject each TX leg is computed once per slot and group end, each RX leg at the block's first and
 * last slot and interpolated in between (n_slots = 1: every leg exact). d_mid = (d_a + d_b) / 2, so the
 * rotation is the product of exp(-j 2 pi tau (tx_a + tx_b) / 4) and the RX legs' counterpart. Returns 0, or
 * -1 when the blocks do not divide V or there are more than MAX_SLOTS slots. */
int rpm_backproject_grouped(const float *x, int64_t n_vg, int64_t n_groups, int64_t n_kb, int64_t n_nu,
                            int64_t n_slots, int64_t n_rx, const float *ends, const float *inv_span,
                            const float *cells, int64_t q_begin, int64_t q_end, float inv_bin, float turns_per_m,
                            float k_lo, float nu0, float inv_dnu, double *out) {
    const int64_t n_v = n_vg / n_groups, S = n_slots, R = n_rx;
    if (S < 1 || S > MAX_SLOTS || R < 1 || n_v % (S * R)) return -1;
    float fk[TILE], fn[TILE], cs[TILE], sn[TILE], ar[TILE] = {0}, ai[TILE] = {0}, cx[TILE], cy[TILE], cz[TILE];
    float ta[MAX_SLOTS][TILE], tb[MAX_SLOTS][TILE], tcs[MAX_SLOTS][TILE], tsn[MAX_SLOTS][TILE];
    float ra[TILE], rb[TILE], ga[TILE], gb[TILE], rcs[TILE], rsn[TILE], ucs[TILE], usn[TILE];
    int32_t idx[TILE];
    const float last_k = (float)(n_kb - 2), last_n = (float)(n_nu - 2), q4 = 0.25f * turns_per_m;
    const int64_t blocks = n_v / (S * R);
    for (int64_t q0 = q_begin; q0 < q_end; q0 += TILE) {
        const int n = (int)((q_end - q0) < TILE ? (q_end - q0) : TILE);
        for (int j = 0; j < n; j++) {
            cx[j] = cells[3 * (q0 + j)]; cy[j] = cells[3 * (q0 + j) + 1]; cz[j] = cells[3 * (q0 + j) + 2];
        }
        for (int64_t g = 0; g < n_groups; g++) {
            /* a channel's bin is (sum of its four legs) inv_bin / 4 - k_lo, its Doppler point
             * ((difference of the legs at the two ends) tau / 2 / (len - 1) - nu0) / dnu */
            const float kq = 0.25f * inv_bin, nh = 0.5f * inv_span[g] * turns_per_m * inv_dnu;
            for (int64_t blk = 0; blk < blocks; blk++) {
                const int64_t v0 = blk * S * R;
                for (int64_t s = 0; s < S; s++) {  /* the TX legs at the group's ends, and their rotation */
                    const float *e = ends + 12 * ((v0 + s * R) * n_groups + g);
                    leg(e, cx, cy, cz, n, ta[s]);
                    leg(e + 6, cx, cy, cz, n, tb[s]);
                    rotation(ta[s], tb[s], q4, n, tcs[s], tsn[s]);
                    affine(ta[s], tb[s], kq, nh, 0.0f, 0.0f, n);    /* ta, tb := its bin and Doppler parts */
                }
                for (int64_t r = 0; r < R; r++) {
                    const float *e0 = ends + 12 * ((v0 + r) * n_groups + g);
                    leg(e0 + 3, cx, cy, cz, n, ra);
                    leg(e0 + 9, cx, cy, cz, n, rb);
                    if (S > 1) {                  /* the RX legs' growth per slot at both ends */
                        const float *e1 = ends + 12 * ((v0 + (S - 1) * R + r) * n_groups + g);
                        leg(e1 + 3, cx, cy, cz, n, ga);
                        leg(e1 + 9, cx, cy, cz, n, gb);
                        const float per_slot = 1.0f / (float)(S - 1);
                        for (int j = 0; j < n; j++) {
                            ga[j] = (ga[j] - ra[j]) * per_slot;
                            gb[j] = (gb[j] - rb[j]) * per_slot;
                        }
                        rotation(ga, gb, q4, n, ucs, usn);
                        affine(ga, gb, kq, nh, 0.0f, 0.0f, n);
                    } else {                      /* one slot: no growth, no step */
                        for (int j = 0; j < n; j++) { ga[j] = 0.0f; gb[j] = 0.0f; ucs[j] = 1.0f; usn[j] = 0.0f; }
                    }
                    rotation(ra, rb, q4, n, rcs, rsn);
                    affine(ra, rb, kq, nh, k_lo, nu0 * inv_dnu, n);
                    for (int64_t s = 0; s < S; s++) {
                        const float fs = (float)s;
                        const float *pa = ta[s], *pb = tb[s], *tc = tcs[s], *ts = tsn[s];
                        int j = 0;
#ifdef VW
                        for (; j + VW <= n; j += VW) {
                            const vf k = v_add(v_load(pa + j), v_fma(v_set(fs), v_load(ga + j), v_load(ra + j)));
                            const vf nu = v_add(v_load(pb + j), v_fma(v_set(fs), v_load(gb + j), v_load(rb + j)));
                            const vf k0 = v_floor(k), n0 = v_floor(nu);
                            const vmask valid = v_mand(v_mand(v_le(v_set(0.0f), k0), v_le(k0, v_set(last_k))),
                                                       v_mand(v_le(v_set(0.0f), n0), v_le(n0, v_set(last_n))));
                            v_store_int(idx + j, v_keep(valid, v_fma(k0, v_set((float)n_nu), n0)));
                            v_store(fk + j, v_sub(k, k0));
                            v_store(fn + j, v_sub(nu, n0));
                            v_both_legs(valid, tc, ts, rcs, rsn, ucs, usn, s + 1 < S, cs, sn, j);
                        }
#endif
                        for (; j < n; j++) {
                            const float k = pa[j] + (ra[j] + fs * ga[j]), k0 = floorf(k);
                            const float nu = pb[j] + (rb[j] + fs * gb[j]), n0 = floorf(nu);   /* grid units */
                            const float valid = (k0 >= 0.0f && k0 <= last_k && n0 >= 0.0f && n0 <= last_n) ? 1.0f : 0.0f;
                            idx[j] = (int32_t)(valid != 0.0f ? k0 * (float)n_nu + n0 : 0.0f);
                            fk[j] = k - k0;
                            fn[j] = nu - n0;
                            both_legs(valid, tc[j], ts[j], rcs + j, rsn + j, ucs[j], usn[j], s + 1 < S, cs + j, sn + j);
                        }
                        const int64_t vg = (v0 + s * R + r) * n_groups + g, ahead = vg + AHEAD * n_groups;
                        if (ahead < n_vg && n > 0)    /* that table's rows of this tile's bins, AHEAD on */
                            prefetch_band(x + 2 * ahead * n_kb * n_nu, (int)(idx[0] / n_nu), (int)(idx[n - 1] / n_nu),
                                          (int)n_kb, (int)n_nu);
                        lookup(x + 2 * vg * n_kb * n_nu, n_nu, idx, fk, fn, cs, sn, ar, ai, n);
                    }
                }
            }
            add_tile(out + 2 * q0, ar, ai, n);    /* each group's float sums into the double accumulators */
        }
    }
    return 0;
}


#ifdef __AVX512F__
/* rpm_group_fft's table for the sixteen range bins kk..kk+15 of one band (col, stride: group_band), a bin a
 * lane: the loops' samples de-interleaved by two permutes, one FFT of sixteen sequences (fft_planes16), the
 * centring, and each half of eight bins transposed back to rows of Doppler points. */
static void group_fft16(const float *col, int64_t stride, int len, int64_t n_fft, const int32_t *rev,
                        const float *tw, int64_t first, const float *pg, int64_t n_nu, int64_t kk, float *xp) {
    static _Thread_local __m512 re[FFT_MAX], im[FFT_MAX];
    const __m512i even = _mm512_setr_epi32(0, 2, 4, 6, 8, 10, 12, 14, 16, 18, 20, 22, 24, 26, 28, 30);
    const __m512i odd = _mm512_add_epi32(even, _mm512_set1_epi32(1));
    for (int64_t j = 0; j < n_fft; j++) { re[j] = _mm512_setzero_ps(); im[j] = _mm512_setzero_ps(); }
    for (int m = 0; m < len; m++) {                   /* sixteen bins of loop m, real and imaginary parts apart */
        const float *p = col + m * stride + 2 * kk;
        const __m512 v0 = _mm512_loadu_ps(p), v1 = _mm512_loadu_ps(p + 16);
        re[rev[m]] = _mm512_permutex2var_ps(v0, even, v1);
        im[rev[m]] = _mm512_permutex2var_ps(v0, odd, v1);
    }
    fft_planes16(re, im, n_fft, tw);
    for (int64_t i = 0; i < n_nu; i += 4) {          /* centred, and back to rows of Doppler points */
        __m256 lo[8], hi[8];
        for (int q = 0; q < 4; q++) {
            const int64_t f = (first + i + q) & (n_fft - 1);
            const __m512 cr = _mm512_set1_ps(pg[2 * (i + q)]), ci = _mm512_set1_ps(pg[2 * (i + q) + 1]);
            const __m512 r = _mm512_fmsub_ps(re[f], cr, _mm512_mul_ps(im[f], ci));
            const __m512 m_ = _mm512_fmadd_ps(re[f], ci, _mm512_mul_ps(im[f], cr));
            lo[2 * q] = _mm512_castps512_ps256(r);
            lo[2 * q + 1] = _mm512_castps512_ps256(m_);
            hi[2 * q] = _mm256_castpd_ps(_mm512_extractf64x4_pd(_mm512_castps_pd(r), 1));
            hi[2 * q + 1] = _mm256_castpd_ps(_mm512_extractf64x4_pd(_mm512_castps_pd(m_), 1));
        }
        transpose8(lo);                              /* lo[l] = bin kk + l's (re, im) at points i..i+3 */
        transpose8(hi);
        for (int l = 0; l < 8; l++) {
            _mm256_storeu_ps(xp + 2 * ((kk + l) * n_nu + i), lo[l]);
            _mm256_storeu_ps(xp + 2 * ((kk + 8 + l) * n_nu + i), hi[l]);
        }
    }
}
#endif

/* rpm_group_fft: the table of rpm_group_dft by an FFT over the group's loops, for long groups. With the grid
 * nu_i = (i - n0) / n_fft (dnu = 1 / n_fft, n0 an integer), the centred DFT is
 *   X(k, nu_i) = exp(j 2 pi nu_i (len - 1) / 2) F[(i - n0) mod n_fft],   F = FFT of the group's loops, zero padded,
 * exactly (the loop index is an integer): one FFT of n_fft points per range bin instead of n_nu sums of len
 * terms. Eight range bins share a vector (fft_planes8), sixteen with AVX-512 (group_fft16). post: (n_groups, n_nu, 2)
 * the centring factors exp(j 2 pi nu_i (len_g - 1) / 2); first = (-n0) mod n_fft, the FFT index of grid point 0.
 * Same arguments and output as rpm_group_dft otherwise. Returns 0, or -1 where this build, n_fft or n_nu
 * cannot (n_fft a power of two, 8 <= n_fft <= FFT_MAX, len <= n_fft, n_nu % 4 == 0). */
int rpm_group_fft(const float *spec, int64_t n_virtual, int64_t n_bins, const int32_t *group_start,
                  const int32_t *group_len, int64_t n_groups, int64_t n_fft, const float *tw, int64_t first,
                  const float *post, int64_t n_nu, int64_t k_lo, int64_t n_kb, int64_t vg_begin, int64_t vg_end,
                  float *x) {
#if RPM_AVX2
    if (n_fft < 8 || n_fft > FFT_MAX || (n_fft & (n_fft - 1)) || n_nu % 4 || n_nu > MAX_NU) return -1;
    for (int64_t g = 0; g < n_groups; g++)
        if (group_len[g] > n_fft) return -1;
    static _Thread_local __m256 re[FFT_MAX], im[FFT_MAX];
    static const int lane_bin[8] = {0, 1, 4, 5, 2, 3, 6, 7};   /* the bin each lane holds after the de-interleave */
    int32_t rev[FFT_MAX];
    bit_reversal(rev, n_fft);
    for (int64_t vg = vg_begin; vg < vg_end; vg++) {
        const int64_t v = vg / n_groups, g = vg % n_groups;
        const int len = group_len[g];
        int64_t stride;
        const float *col = group_band(spec, n_virtual, n_bins, group_start[g], v, len, k_lo, n_kb, &stride);
        const float *pg = post + 2 * g * n_nu;
        float *xp = x + 2 * vg * n_kb * n_nu;
        int64_t kk = 0;
#ifdef __AVX512F__
        for (; kk + 16 <= n_kb; kk += 16) group_fft16(col, stride, len, n_fft, rev, tw, first, pg, n_nu, kk, xp);
#endif
        for (; kk < n_kb; kk += 8) {
            const int bins = (int)(n_kb - kk < 8 ? n_kb - kk : 8);
            for (int64_t j = 0; j < n_fft; j++) { re[j] = _mm256_setzero_ps(); im[j] = _mm256_setzero_ps(); }
            for (int m = 0; m < len; m++) {           /* eight bins of loop m, real and imaginary parts apart */
                const float *p = col + m * stride + 2 * kk;
                __m256 v0, v1;
                if (bins == 8) {
                    v0 = _mm256_loadu_ps(p);
                    v1 = _mm256_loadu_ps(p + 8);
                } else {
                    float t[16] = {0};
                    memcpy(t, p, 2 * (size_t)bins * sizeof(float));
                    v0 = _mm256_loadu_ps(t);
                    v1 = _mm256_loadu_ps(t + 8);
                }
                re[rev[m]] = _mm256_shuffle_ps(v0, v1, 0x88);
                im[rev[m]] = _mm256_shuffle_ps(v0, v1, 0xDD);
            }
            fft_planes8(re, im, n_fft, tw);
            for (int64_t i = 0; i < n_nu; i += 4) {   /* centred, and back to rows of Doppler points */
                __m256 o[8];
                for (int q = 0; q < 4; q++) {
                    const int64_t f = (first + i + q) & (n_fft - 1);
                    const __m256 cr = _mm256_set1_ps(pg[2 * (i + q)]), ci = _mm256_set1_ps(pg[2 * (i + q) + 1]);
                    o[2 * q] = _mm256_fmsub_ps(re[f], cr, _mm256_mul_ps(im[f], ci));
                    o[2 * q + 1] = _mm256_fmadd_ps(re[f], ci, _mm256_mul_ps(im[f], cr));
                }
                transpose8(o);                       /* o[l] = lane l's (re, im) at points i..i+3 */
                for (int l = 0; l < 8; l++)
                    if (lane_bin[l] < bins) _mm256_storeu_ps(xp + 2 * ((kk + lane_bin[l]) * n_nu + i), o[l]);
            }
        }
    }
    return 0;
#else
    (void)spec; (void)n_virtual; (void)n_bins; (void)group_start; (void)group_len; (void)n_groups; (void)n_fft;
    (void)tw; (void)first; (void)post; (void)n_nu; (void)k_lo; (void)n_kb; (void)vg_begin; (void)vg_end; (void)x;
    return -1;
#endif
}
