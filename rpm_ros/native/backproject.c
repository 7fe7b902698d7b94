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
 * channels it serves, see rpm_backproject); pass 2 takes sixteen cells' bin pairs from one window of the row
 * (two loads, four permutes; AVX-512) or each pair with a 16-byte load and transposes, and accumulates. The
 * cells come sorted by range, so a tile reads a narrow band of each row: the band of the row two RX ahead is
 * asked for before it is needed (prefetch_band). A tile's accumulators stay in L1.
 * Each loop's float sums are added to double accumulators, so the error does not grow with the number
 * of chirp-channels.
 */
#include "geometry.h"

/* spec: (C, K, 2) float32 (complex interleaved), C = n_loops * n_slots * n_rx chirp-channels, loop-major: the
 * n_rx channels of one (loop, slot) share its TX position. tx, rx: (C, 3); cells: (Q, 3); out: (Q, 2) float64,
 * accumulated into (+=) for cells [q_begin, q_end). Returns 0, or -1 without 1 to MAX_SLOTS slots.
 *
 * The two legs apart: per loop, each TX slot's leg |p_tx - q| and rotation once (n_slots square roots and
 * sines), each RX's leg at the loop's first and last slot (two square roots, two sines); in between the RX leg
 * is interpolated linearly in the slot, d_rx(s) = d_rx(0) + s g, its rotation advanced by exp(-j 2 pi h g)
 * from slot to slot (h = turns_per_m / 2). Within one loop (n_slots chirps, half a millisecond) an RX moves on
 * a straight line at constant speed, so the interpolation's error is the chord's, at most D^2 / (8 d) for a
 * displacement D at a distance d: the caller bounds it (rpm_ros/sar/exact.py) and passes n_slots = 1 where it
 * would show, which makes every leg exact. Per chirp-channel what is left is an addition, the bin, the
 * product of the two legs' rotations (pass 1) and the interpolated lookup (pass 2). */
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
                    const int64_t ahead = (l * S + s) * R + r + AHEAD;
                    if (ahead < n_loops * S * R && n > 0)   /* that row's band, AHEAD rows on */
                        prefetch_band(spec + 2 * n_bins * ahead, idx[0], idx[n - 1], (int)n_bins, 1);
                    /* pass 2: load, interpolate, rotate by exp(-j 2 pi u), accumulate */
                    accumulate(spec + 2 * n_bins * ((l * S + s) * R + r), n_bins, idx, frac, cs, sn, ar, ai, n);
                }
            }
            add_tile(out + 2 * q0, ar, ai, n);    /* each loop's float sums into the double accumulators */
        }
    }
    return 0;
}
