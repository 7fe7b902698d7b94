/* Exact back-projection on the CPU (method.md section 2, step 2), written for SIMD (AVX-512 or AVX2).
 *
 * Same arithmetic as rpm_ros/sar/kernels.py::_kernel, in frame-local float32 coordinates:
 *   d = (|p_tx - q| + |p_rx - q|) / 2                      bistatic range [m]
 *   k = d * inv_bin, i0 = floor(k), f = k - i0             fractional bin of the range spectrum
 *   s = S[c, i0] + f (S[c, i0 + 1] - S[c, i0])             linear interpolation (0 past the last bin pair)
 *   u = t - rint(t), t = d * turns_per_m                   phase in turns, reduced to [-1/2, 1/2]
 *   M[q] += s * exp(-j 2 pi u)
 *
 * Cells are processed in tiles; inside a tile the chirp-channels are the outer loop. Pass 1 is pure
 * arithmetic over the tile, VW cells per vector: the bin, and the rotation exp(-j 2 pi u) as the product
 * of the TX leg's and the RX leg's (each leg's square root and polynomial sine/cosine shared between the
 * channels it serves, see rpm_backproject); pass 2 loads each cell's bin pair (16 bytes), transposes
 * eight cells' pairs into planes and accumulates. A tile's accumulators and one spectrum row stay in L1.
 * Each loop's float sums are added to double accumulators, so the error does not grow with the number
 * of chirp-channels.
 */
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

#if RPM_AVX2
/* Eight cells' complex pairs (p[0], p[1]) at p = base + 2 q[j]: 16-byte loads transposed into planes,
 * re0 = Re p[0], im0 = Im p[0], re1 = Re p[1], im1 = Im p[1] (cell j in lane j). */
static inline void load_pairs8(const float *base, const int32_t *q, __m256 *re0, __m256 *im0, __m256 *re1,
                               __m256 *im1) {
    const __m256 p04 = _mm256_loadu2_m128(base + 2 * q[4], base + 2 * q[0]);
    const __m256 p15 = _mm256_loadu2_m128(base + 2 * q[5], base + 2 * q[1]);
    const __m256 p26 = _mm256_loadu2_m128(base + 2 * q[6], base + 2 * q[2]);
    const __m256 p37 = _mm256_loadu2_m128(base + 2 * q[7], base + 2 * q[3]);
    const __m256 t0 = _mm256_unpacklo_ps(p04, p15), t1 = _mm256_unpackhi_ps(p04, p15);
    const __m256 t2 = _mm256_unpacklo_ps(p26, p37), t3 = _mm256_unpackhi_ps(p26, p37);
    *re0 = _mm256_shuffle_ps(t0, t2, 0x44); *im0 = _mm256_shuffle_ps(t0, t2, 0xEE);
    *re1 = _mm256_shuffle_ps(t1, t3, 0x44); *im1 = _mm256_shuffle_ps(t1, t3, 0xEE);
}

/* (ar, ai) += (sr + i si) (c - i s) for eight cells. */
static inline void rotate_add8(__m256 sr, __m256 si, const float *cs, const float *sn, float *ar, float *ai) {
    const __m256 c = _mm256_loadu_ps(cs), s = _mm256_loadu_ps(sn);
    _mm256_storeu_ps(ar, _mm256_fmadd_ps(si, s, _mm256_fmadd_ps(sr, c, _mm256_loadu_ps(ar))));
    _mm256_storeu_ps(ai, _mm256_fnmadd_ps(sr, s, _mm256_fmadd_ps(si, c, _mm256_loadu_ps(ai))));
}
#endif

/* out[2j], out[2j + 1] += ar[j], ai[j] (a tile's float sums into its double accumulators); ar, ai := 0. */
static inline void add_tile(double *out, float *ar, float *ai, int n) {
    for (int j = 0; j < n; j++) {
        out[2 * j] += ar[j]; out[2 * j + 1] += ai[j];
        ar[j] = 0.0f; ai[j] = 0.0f;
    }
}

/* Pass 2 for one chirp-channel: (ar[j], ai[j]) += S(idx[j] + frac[j]) (cs[j] - i sn[j]); each cell's bin
 * pair is one 16-byte load. */
static inline void accumulate(const float *row, const int32_t *idx, const float *frac, const float *cs,
                              const float *sn, float *ar, float *ai, int n) {
    int j = 0;
#if RPM_AVX2
    for (; j + 8 <= n; j += 8) {
        __m256 r0, i0, r1, i1;
        load_pairs8(row, idx + j, &r0, &i0, &r1, &i1);
        const __m256 f = _mm256_loadu_ps(frac + j);
        rotate_add8(_mm256_fmadd_ps(f, _mm256_sub_ps(r1, r0), r0), _mm256_fmadd_ps(f, _mm256_sub_ps(i1, i0), i0),
                    cs + j, sn + j, ar + j, ai + j);
    }
#endif
    for (; j < n; j++) {
        const float *p = row + 2 * idx[j];
        const float sr = p[0] + frac[j] * (p[2] - p[0]);
        const float si = p[1] + frac[j] * (p[3] - p[1]);
        ar[j] += sr * cs[j] + si * sn[j];
        ai[j] += si * cs[j] - sr * sn[j];
    }
}

/* |p - q| [m] of the tile's cells. */
static void leg(const float *p, const float *cx, const float *cy, const float *cz, int n, float *d) {
    int j = 0;
#ifdef VW
    const vf px = v_set(p[0]), py = v_set(p[1]), pz = v_set(p[2]);
    for (; j + VW <= n; j += VW) {
        const vf ex = v_sub(v_load(cx + j), px), ey = v_sub(v_load(cy + j), py), ez = v_sub(v_load(cz + j), pz);
        v_store(d + j, v_sqrt(v_fma(ez, ez, v_fma(ey, ey, v_mul(ex, ex)))));
    }
#endif
    for (; j < n; j++) {
        const float ex = cx[j] - p[0], ey = cy[j] - p[1], ez = cz[j] - p[2];
        d[j] = sqrtf(ex * ex + ey * ey + ez * ez);
    }
}

/* (cos, sin)(2 pi h (a + b)) of the tile's cells (h: turns per metre); b may be 0 (none). */
static void rotation(const float *a, const float *b, float h, int n, float *cs, float *sn) {
    int j = 0;
#ifdef VW
    for (; j + VW <= n; j += VW) {
        const vf t = v_mul(b ? v_add(v_load(a + j), v_load(b + j)) : v_load(a + j), v_set(h));
        vf sv, cv;
        v_sincos_turns(v_sub(t, v_rint(t)), &sv, &cv);
        v_store(sn + j, sv);
        v_store(cs + j, cv);
    }
#endif
    for (; j < n; j++) {
        const float t = (b ? a[j] + b[j] : a[j]) * h;
        sincos_turns(t - rintf(t), sn + j, cs + j);
    }
}

/* One cell's rotation (cs, sn) = valid (TX leg's (tc, ts)) (RX leg's (*rc, *rs)), and where next, the RX leg's
 * rotation advanced one slot by (uc, us). */
static inline void both_legs(float valid, float tc, float ts, float *rc, float *rs, float uc, float us, int next,
                             float *cs, float *sn) {
    const float bc = *rc, bs = *rs;
    *cs = valid * (tc * bc - ts * bs);
    *sn = valid * (ts * bc + tc * bs);
    if (next) {
        *rc = bc * uc - bs * us;
        *rs = bs * uc + bc * us;
    }
}

#ifdef VW
/* both_legs for VW cells at j: the masked product stored in (cs, sn), the RX rotation advanced where next. */
static inline void v_both_legs(vmask valid, const float *tc, const float *ts, float *rc, float *rs, const float *uc,
                               const float *us, int next, float *cs, float *sn, int j) {
    const vf ac = v_load(tc + j), as = v_load(ts + j), bc = v_load(rc + j), bs = v_load(rs + j);
    v_store(cs + j, v_keep(valid, v_fnma(as, bs, v_mul(ac, bc))));
    v_store(sn + j, v_keep(valid, v_fma(as, bc, v_mul(ac, bs))));
    if (next) {
        const vf gc = v_load(uc + j), gs = v_load(us + j);
        v_store(rc + j, v_fnma(bs, gs, v_mul(bc, gc)));
        v_store(rs + j, v_fma(bs, gc, v_mul(bc, gs)));
    }
}
#endif

/* spec: (C, K, 2) float32 (complex interleaved), C = n_loops * n_slots * n_rx chirp-channels, loop-major: the
 * n_rx channels of one (loop, slot) share its TX position. tx, rx: (C, 3); cells: (Q, 3); out: (Q, 2) float64,
 * accumulated into (+=) for cells [q_begin, q_end). Returns 0, or -1 without 1 to MAX_SLOTS slots.
 *
 * The two legs apart: per loop, each TX slot's leg |p_tx - q| and rotation once (n_slots square roots and
 * sines), each RX's leg at the loop's first and last slot (two square roots, two sines); in between the RX leg
 * is interpolated linearly in the slot, d_rx(s) = d_rx(0) + s g, its rotation advanced by exp(-j 2 pi h g)
 * from slot to slot (h = turns_per_m / 2). Within one loop (n_slots chirps, half a millisecond) an RX moves on
 * a straight line at constant speed, so the interpolation's error is the chord's, at most D^2 / (8 d) for a
 * displacement D at a distance d: the caller bounds it (rpm_ros/sar/native.py) and passes n_slots = 1 where it
 * would show, which makes every leg exact. Per chirp-channel what is left is an addition, the bin, the
 * product of the two legs' rotations (pass 1) and the interpolated lookup (pass 2). */
#define MAX_SLOTS 16
int rpm_backproject(const float *spec, int64_t n_loops, int64_t n_slots, int64_t n_rx, int64_t n_bins,
                    const float *tx, const float *rx, const float *cells, int64_t q_begin, int64_t q_end,
                    float inv_bin, float turns_per_m, double *out) {
    if (n_slots < 1 || n_slots > MAX_SLOTS) return -1;
    float cx[TILE], cy[TILE], cz[TILE], ar[TILE] = {0}, ai[TILE] = {0};
    float dtx[MAX_SLOTS][TILE], tcs[MAX_SLOTS][TILE], tsn[MAX_SLOTS][TILE];
    float d0[TILE], grow[TILE], rcs[TILE], rsn[TILE], ucs[TILE], usn[TILE];
    float frac[TILE], cs[TILE], sn[TILE];
    int32_t idx[TILE];
    const float h = 0.5f * turns_per_m, hb = 0.5f * inv_bin, last_pair = (float)(n_bins - 2);
    const int64_t S = n_slots, R = n_rx;
    for (int64_t q0 = q_begin; q0 < q_end; q0 += TILE) {
        const int n = (int)((q_end - q0) < TILE ? (q_end - q0) : TILE);
        for (int j = 0; j < n; j++) {            /* the tile's cells, one array per coordinate */
            cx[j] = cells[3 * (q0 + j)]; cy[j] = cells[3 * (q0 + j) + 1]; cz[j] = cells[3 * (q0 + j) + 2];
        }
        for (int64_t l = 0; l < n_loops; l++) {
            for (int64_t s = 0; s < S; s++) {
                leg(tx + 3 * ((l * S + s) * R), cx, cy, cz, n, dtx[s]);
                rotation(dtx[s], 0, h, n, tcs[s], tsn[s]);
            }
            for (int64_t r = 0; r < R; r++) {
                leg(rx + 3 * (l * S * R + r), cx, cy, cz, n, d0);
                rotation(d0, 0, h, n, rcs, rsn);
                if (S > 1) {                      /* the leg's growth per slot, and its rotation */
                    leg(rx + 3 * ((l * S + S - 1) * R + r), cx, cy, cz, n, grow);
                    const float per_slot = 1.0f / (float)(S - 1);
                    for (int j = 0; j < n; j++) grow[j] = (grow[j] - d0[j]) * per_slot;
                    rotation(grow, 0, h, n, ucs, usn);
                } else {                          /* one slot: no growth, no step */
                    for (int j = 0; j < n; j++) { grow[j] = 0.0f; ucs[j] = 1.0f; usn[j] = 0.0f; }
                }
                for (int64_t s = 0; s < S; s++) {
                    const float fs = (float)s;
                    const float *dt = dtx[s], *tc = tcs[s], *ts = tsn[s];
                    int j = 0;
#ifdef VW
                    for (; j + VW <= n; j += VW) {   /* pass 1: bin and rotation of (loop, slot s, RX r) */
                        const vf d = v_add(v_load(dt + j), v_fma(v_set(fs), v_load(grow + j), v_load(d0 + j)));
                        const vf k = v_mul(d, v_set(hb)), k0 = v_floor(k);
                        const vmask valid = v_le(k0, v_set(last_pair));
                        v_store_int(idx + j, v_keep(valid, k0));
                        v_store(frac + j, v_sub(k, k0));
                        v_both_legs(valid, tc, ts, rcs, rsn, ucs, usn, s + 1 < S, cs, sn, j);
                    }
#endif
                    for (; j < n; j++) {
                        const float d = dt[j] + d0[j] + fs * grow[j];
                        const float k = d * hb, k0 = floorf(k);
                        const float valid = (k0 <= last_pair) ? 1.0f : 0.0f;
                        idx[j] = (int32_t)(k0 <= last_pair ? k0 : 0.0f);
                        frac[j] = k - k0;
                        both_legs(valid, tc[j], ts[j], rcs + j, rsn + j, ucs[j], usn[j], s + 1 < S, cs + j, sn + j);
                    }
                    /* pass 2: load, interpolate, rotate by exp(-j 2 pi u), accumulate */
                    accumulate(spec + 2 * n_bins * ((l * S + s) * R + r), idx, frac, cs, sn, ar, ai, n);
                }
            }
            add_tile(out + 2 * q0, ar, ai, n);    /* each loop's float sums into the double accumulators */
        }
    }
    return 0;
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
 * group the range migrates by a fraction of a bin: 16 loops at 1 m/s move 9 mm, a whole 64-loop frame 35 mm;
 * the bin is 30 mm with 2x padding, 59 mm without). A cell so near that its range is not linear over the
 * group gets shorter groups from the caller (rpm_ros/sar/grouped.py, group_sizes); rpm_group_fft tabulates
 * the same X by an FFT for long groups.
 */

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
                        const int64_t vg = (v0 + s * R + r) * n_groups + g;
                        lookup(x + 2 * vg * n_kb * n_nu, n_nu, idx, fk, fn, cs, sn, ar, ai, n);
                    }
                }
            }
            add_tile(out + 2 * q0, ar, ai, n);    /* each group's float sums into the double accumulators */
        }
    }
    return 0;
}

/* ---- Range-FFT preparation and centring (rpm_ros/radar/range_fft.py), fused ---------------------------
 *
 * rpm_range_prep: for rows [r_begin, r_end) of x (rows, n), out[r, :n] = (x[r] - mean(x[r])) w g[r % p] and
 * out[r, n:m] = 0 (the zero padding of the FFT); g: one gain per row of a period of p rows (the aperture
 * taper, per TX slot and RX; p = 1 and g = {1} without). rpm_rows_times: x[r, :] *= ramp for rows
 * [r_begin, r_end) of x (rows, m). Complex values interleaved (re, im) in float32. */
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

/* rpm_range_fft: rpm_range_prep, the FFT of each row and rpm_rows_times in one pass, eight rows at a time (AVX2):
 * the rows' prepared samples are transposed into planes (one vector holds a sample of the eight rows), in
 * bit-reversed order, and transformed by radix-2 butterflies, two stages at a time, on whole vectors (twiddles
 * tw: (m / 2, 2), exp(-j 2 pi k / m)); the spectra are centred (ramp, (m, 2)) and transposed back. m a power of
 * two, 8 <= m <= FFT_MAX.
 * Rows [r_begin, r_end) of x (rows, n) into out (rows, m); x complex float32, or int16 I/Q pairs where iq16 is
 * nonzero (a recorded frame as it comes, converted row by row in L1); the last rows of a block of eight that pass
 * r_end are read as zeros and not written. Returns 0, or -1 where this build or m cannot (the caller then takes
 * rpm_range_prep, a library FFT and rpm_rows_times). */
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

int rpm_range_fft(const void *x, int64_t iq16, int64_t r_begin, int64_t r_end, int64_t n, int64_t m,
                  const float *w, const float *g, int64_t p, const float *tw, const float *ramp, float *out) {
#if RPM_AVX2
    if (m < 8 || m > FFT_MAX || (m & (m - 1)) || n > m || n % 4) return -1;
    static _Thread_local __m256 re[FFT_MAX], im[FFT_MAX];
    static _Thread_local float prepared[8][2 * FFT_MAX];
    int32_t rev[FFT_MAX];                          /* bit-reversed sample order */
    bit_reversal(rev, m);
    for (int64_t r0 = r_begin; r0 < r_end; r0 += 8) {
        const int rows = (int)(r_end - r0 < 8 ? r_end - r0 : 8);
        for (int i = 0; i < 8; i++) {            /* mean removed, windowed, the row's gain */
            float *o = prepared[i];
            if (i >= rows) { for (int64_t j = 0; j < 2 * n; j++) o[j] = 0.0f; continue; }
            if (iq16) {                          /* int16 I/Q: to float in place first */
                iq16_row((const int16_t *)x + 2 * (r0 + i) * n, n, o);
                prepare_row(o, n, w, g[(r0 + i) % p], o);
            } else {
                prepare_row((const float *)x + 2 * (r0 + i) * n, n, w, g[(r0 + i) % p], o);
            }
        }
        for (int64_t j = n; j < m; j++) { re[rev[j]] = _mm256_setzero_ps(); im[rev[j]] = _mm256_setzero_ps(); }
        for (int64_t j = 0; j < n; j += 4) {      /* four samples of the eight rows into planes */
            __m256 v[8];
            for (int i = 0; i < 8; i++) v[i] = _mm256_loadu_ps(prepared[i] + 2 * j);
            transpose8(v);                       /* v[2 q] = Re sample j + q of the eight rows, v[2 q + 1] = Im */
            for (int q = 0; q < 4; q++) { re[rev[j + q]] = v[2 * q]; im[rev[j + q]] = v[2 * q + 1]; }
        }
        fft_planes(re, im, m, tw);
        for (int64_t k = 0; k < m; k += 4) {      /* centred, and back to rows */
            __m256 v[8];
            for (int q = 0; q < 4; q++) {
                const __m256 cr = _mm256_set1_ps(ramp[2 * (k + q)]), ci = _mm256_set1_ps(ramp[2 * (k + q) + 1]);
                v[2 * q] = _mm256_fmsub_ps(re[k + q], cr, _mm256_mul_ps(im[k + q], ci));
                v[2 * q + 1] = _mm256_fmadd_ps(re[k + q], ci, _mm256_mul_ps(im[k + q], cr));
            }
            transpose8(v);                       /* v[i] = row i's (re, im) of bins k..k+3 */
            for (int i = 0; i < rows; i++) _mm256_storeu_ps(out + 2 * ((r0 + i) * m + k), v[i]);
        }
    }
    return 0;
#else
    (void)x; (void)iq16; (void)r_begin; (void)r_end; (void)n; (void)m; (void)w; (void)g; (void)p; (void)tw;
    (void)ramp; (void)out;
    return -1;
#endif
}

/* rpm_group_fft: the table of rpm_group_dft by an FFT over the group's loops, for long groups. With the grid
 * nu_i = (i - n0) / n_fft (dnu = 1 / n_fft, n0 an integer), the centred DFT is
 *   X(k, nu_i) = exp(j 2 pi nu_i (len - 1) / 2) F[(i - n0) mod n_fft],   F = FFT of the group's loops, zero padded,
 * exactly (the loop index is an integer): one FFT of n_fft points per range bin instead of n_nu sums of len
 * terms. Eight range bins share a vector (fft_planes, as the range FFT's eight rows). post: (n_groups, n_nu, 2)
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
        for (int64_t kk = 0; kk < n_kb; kk += 8) {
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
            fft_planes(re, im, n_fft, tw);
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

/* FMCW synthesis, the simulator's signal model (rpm_ros/sim/fmcw.py), summed over paths. For
 * chirp-channel c and path p (positions in double):
 *   L = |tx_c - a_p| + |rx_c - b_p| + extra_c                   two-way path [m]
 *   t0 = L carrier + psi_p, w = L beat                          phase [turns], beat [turns/sample]
 *   out_c[m] = sum_p mag_p exp(+j 2 pi (t0 + w m)),  m = 0..n-1
 * Samples go in blocks of SYN_LANES: the phase at each block's first sample, reduced in double, times the
 * rotation of each lane within a block, both from sincos_turns: no recurrence, so the error does not grow
 * with m. out: (C, n, 2) float32, interleaved; rows [c_begin, c_end) are written. Returns 0, or -1 when n
 * exceeds SYN_MAX_SAMPLES. */
#define SYN_MAX_SAMPLES 4096
#ifdef VW
#define SYN_LANES VW
#else
#define SYN_LANES 8
#endif
#define SYN_BLOCKS (SYN_MAX_SAMPLES / SYN_LANES)

int rpm_synthesize(float *out, int64_t c_begin, int64_t c_end, int64_t n, const double *tx, const double *rx,
                   const double *extra, const double *a, const double *b, const float *mag, const double *psi,
                   int64_t n_paths, double carrier, double beat) {
    if (n > SYN_MAX_SAMPLES || n < 1) return -1;
    const int64_t blocks = (n + SYN_LANES - 1) / SYN_LANES;
    const int64_t padded = (blocks + SYN_LANES - 1) / SYN_LANES * SYN_LANES;  /* block starts, whole vectors */
    float acc_re[SYN_MAX_SAMPLES], acc_im[SYN_MAX_SAMPLES];
    float start[SYN_BLOCKS + SYN_LANES], start_sin[SYN_BLOCKS + SYN_LANES], start_cos[SYN_BLOCKS + SYN_LANES];
    float lane[SYN_LANES];
#ifndef VW
    float lane_sin[SYN_LANES], lane_cos[SYN_LANES];
#endif
    for (int64_t k = blocks; k < padded; k++) start[k] = 0.0f;
    for (int64_t c = c_begin; c < c_end; c++) {
        for (int64_t m = 0; m < blocks * SYN_LANES; m++) acc_re[m] = acc_im[m] = 0.0f;
        const double *t = tx + 3 * c, *r = rx + 3 * c;
        for (int64_t p = 0; p < n_paths; p++) {
            const double *ap = a + 3 * p, *bp = b + 3 * p;
            const double L = sqrt((t[0] - ap[0]) * (t[0] - ap[0]) + (t[1] - ap[1]) * (t[1] - ap[1]) +
                                  (t[2] - ap[2]) * (t[2] - ap[2])) +
                             sqrt((r[0] - bp[0]) * (r[0] - bp[0]) + (r[1] - bp[1]) * (r[1] - bp[1]) +
                                  (r[2] - bp[2]) * (r[2] - bp[2])) +
                             extra[c];
            double t0 = L * carrier + psi[p], w = L * beat;
            t0 -= floor(t0);
            w -= floor(w);
            double wb = w * SYN_LANES;
            wb -= floor(wb);
            for (int j = 0; j < SYN_LANES; j++) {
                const double u = w * j;
                lane[j] = (float)(u - rint(u));
            }
            for (int64_t k = 0; k < blocks; k++) {
                const double u = t0 + wb * (double)k;
                start[k] = (float)(u - rint(u));
            }
            const float g = mag[p];
#ifdef VW
            vf ls, lc;
            v_sincos_turns(v_load(lane), &ls, &lc);
            const vf vg = v_set(g);
            for (int64_t k = 0; k < padded; k += VW) {
                vf s, co;
                v_sincos_turns(v_load(start + k), &s, &co);
                v_store(start_sin + k, v_mul(s, vg));
                v_store(start_cos + k, v_mul(co, vg));
            }
            for (int64_t k = 0; k < blocks; k++) {
                const vf er = v_set(start_cos[k]), ei = v_set(start_sin[k]);
                vf ar = v_load(acc_re + k * VW), ai = v_load(acc_im + k * VW);
                ar = v_fnma(ei, ls, v_fma(er, lc, ar));
                ai = v_fma(ei, lc, v_fma(er, ls, ai));
                v_store(acc_re + k * VW, ar);
                v_store(acc_im + k * VW, ai);
            }
#else
            for (int j = 0; j < SYN_LANES; j++) sincos_turns(lane[j], &lane_sin[j], &lane_cos[j]);
            for (int64_t k = 0; k < blocks; k++) {
                float s, co;
                sincos_turns(start[k], &s, &co);
                start_sin[k] = s * g;
                start_cos[k] = co * g;
            }
            for (int64_t k = 0; k < blocks; k++)
                for (int j = 0; j < SYN_LANES; j++) {
                    const float er = start_cos[k], ei = start_sin[k];
                    acc_re[k * SYN_LANES + j] += er * lane_cos[j] - ei * lane_sin[j];
                    acc_im[k * SYN_LANES + j] += er * lane_sin[j] + ei * lane_cos[j];
                }
#endif
        }
        float *o = out + 2 * n * c;
        for (int64_t m = 0; m < n; m++) {
            o[2 * m] = acc_re[m];
            o[2 * m + 1] = acc_im[m];
        }
    }
    return 0;
}
