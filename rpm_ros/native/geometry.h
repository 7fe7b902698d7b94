/* The legs, rotations and accumulations shared by the exact (backproject.c) and grouped (grouped.c)
 * back-projection. */
#ifndef RPM_GEOMETRY_H
#define RPM_GEOMETRY_H
#include "simd.h"

#define MAX_SLOTS 16  /* TX slots one loop interpolates between (rpm_backproject) */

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

/* Pass 2 for eight cells at j, each cell's bin pair one 16-byte load (accumulate). */
static inline void accumulate8(const float *row, const int32_t *idx, const float *frac, const float *cs,
                               const float *sn, float *ar, float *ai, int j) {
    __m256 r0, i0, r1, i1;
    load_pairs8(row, idx + j, &r0, &i0, &r1, &i1);
    const __m256 f = _mm256_loadu_ps(frac + j);
    rotate_add8(_mm256_fmadd_ps(f, _mm256_sub_ps(r1, r0), r0), _mm256_fmadd_ps(f, _mm256_sub_ps(i1, i0), i0),
                cs + j, sn + j, ar + j, ai + j);
}
#endif

/* A cache hint for the line at p. As asm: gcc deletes a loop of __builtin_prefetch, which it counts free of
 * side effects. */
#if defined(__x86_64__) || defined(__i386__)
#define PREFETCH(p) __asm__ volatile("prefetcht0 (%0)" : : "r"(p))
#elif defined(__aarch64__)
#define PREFETCH(p) __asm__ volatile("prfm pldl1keep, [%0]" : : "r"(p))
#else
#define PREFETCH(p) __builtin_prefetch(p)
#endif

/* Ask for the band of a chirp-channel's spectrum row (or slow-time table) that a tile's cells will read:
 * the bins between those of its first and last cell (sorted by range, they bound it to a few bins), with a
 * margin, each bin `width` complex values (1 in a row; the Doppler points in a table), at most 96 lines. A
 * tile reads a few lines of each of the channels' rows in turn, and without the hint each is a miss to
 * memory. */
#define AHEAD 2  /* rows ahead: the next RX but one at this slot, 2 S chirp-channels later (nearer is too late) */
static inline void prefetch_band(const float *row, int first, int last, int n_bins, int width) {
    int lo = first < last ? first : last, hi = first < last ? last : first;
    lo = lo > 4 ? lo - 4 : 0;
    hi = hi + 6 < n_bins ? hi + 6 : n_bins - 1;
    int lines = (2 * (hi + 1 - lo) * width + 15) / 16;  /* 16 floats a line */
    lines = lines < 96 ? lines : 96;
    const float *p = row + ((2 * (int64_t)lo * width) & ~(int64_t)15);
    for (int k = 0; k < lines; k++) PREFETCH(p + 16 * k);
}

/* out[2j], out[2j + 1] += ar[j], ai[j] (a tile's float sums into its double accumulators); ar, ai := 0. */
static inline void add_tile(double *out, float *ar, float *ai, int n) {
    for (int j = 0; j < n; j++) {
        out[2 * j] += ar[j]; out[2 * j + 1] += ai[j];
        ar[j] = 0.0f; ai[j] = 0.0f;
    }
}

#if defined(__AVX512F__)
/* Sixteen cells' bin pairs from one window of the row, the 16 bins from 7 below the first cell's: where every
 * pair lies in it (cells sorted by range mostly do), two loads of the interleaved row and four permutes give
 * the planes; returns 0 (nothing loaded) where the pairs spread wider or the window would pass the row's end. */
static inline int window_pairs16(const float *row, const int32_t *q, int64_t n_bins, __m512 *re0, __m512 *im0,
                                 __m512 *re1, __m512 *im1) {
    const __m512i k = _mm512_loadu_si512((const void *)q);
    const int base = q[0] > 7 ? q[0] - 7 : 0;       /* the first cell's bin, centred in the window */
    const __m512i off = _mm512_slli_epi32(_mm512_sub_epi32(k, _mm512_set1_epi32(base)), 1);
    if (base > n_bins - 16 || _mm512_cmpgt_epu32_mask(off, _mm512_set1_epi32(28))) return 0;  /* below: huge */
    const __m512 w0 = _mm512_loadu_ps(row + 2 * base), w1 = _mm512_loadu_ps(row + 2 * base + 16);
    const __m512i one = _mm512_set1_epi32(1);
    const __m512i off1 = _mm512_add_epi32(off, one), off2 = _mm512_add_epi32(off1, one);
    *re0 = _mm512_permutex2var_ps(w0, off, w1);
    *im0 = _mm512_permutex2var_ps(w0, off1, w1);
    *re1 = _mm512_permutex2var_ps(w0, off2, w1);
    *im1 = _mm512_permutex2var_ps(w0, _mm512_add_epi32(off2, one), w1);
    return 1;
}
#endif

/* Pass 2 for one chirp-channel: (ar[j], ai[j]) += S(idx[j] + frac[j]) (cs[j] - i sn[j]); each cell's bin
 * pair from a window of the row (window_pairs16) or one 16-byte load. */
static inline void accumulate(const float *row, int64_t n_bins, const int32_t *idx, const float *frac,
                              const float *cs, const float *sn, float *ar, float *ai, int n) {
    int j = 0;
#if defined(__AVX512F__)
    for (; j + 16 <= n; j += 16) {
        __m512 r0, i0, r1, i1;
        if (!window_pairs16(row, idx + j, n_bins, &r0, &i0, &r1, &i1)) {
            accumulate8(row, idx, frac, cs, sn, ar, ai, j);
            accumulate8(row, idx, frac, cs, sn, ar, ai, j + 8);
            continue;
        }
        const __m512 f = _mm512_loadu_ps(frac + j), c = _mm512_loadu_ps(cs + j), s = _mm512_loadu_ps(sn + j);
        const __m512 sr = _mm512_fmadd_ps(f, _mm512_sub_ps(r1, r0), r0);
        const __m512 si = _mm512_fmadd_ps(f, _mm512_sub_ps(i1, i0), i0);
        _mm512_storeu_ps(ar + j, _mm512_fmadd_ps(si, s, _mm512_fmadd_ps(sr, c, _mm512_loadu_ps(ar + j))));
        _mm512_storeu_ps(ai + j, _mm512_fnmadd_ps(sr, s, _mm512_fmadd_ps(si, c, _mm512_loadu_ps(ai + j))));
    }
#endif
#if RPM_AVX2
    for (; j + 8 <= n; j += 8) accumulate8(row, idx, frac, cs, sn, ar, ai, j);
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

#endif
