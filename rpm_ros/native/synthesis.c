/* FMCW synthesis, the simulator's signal model (rpm_ros/sim/fmcw.py), summed over paths. For
 * chirp-channel c and path p (positions in double):
 *   L = |tx_c - a_p| + |rx_c - b_p| + extra_c                   two-way path [m]
 *   t0 = L carrier + psi_p, w = L beat                          phase [turns], beat [turns/sample]
 *   out_c[m] = sum_p mag_p exp(+j 2 pi (t0 + w m)),  m = 0..n-1
 * Samples go in blocks of SYN_LANES: the phase at each block's first sample, reduced in double, times the
 * rotation of each lane within a block, both from sincos_turns: no recurrence, so the error does not grow
 * with m. out: (C, n, 2) float32, interleaved; rows [c_begin, c_end) are written. Returns 0, or -1 when n
 * exceeds SYN_MAX_SAMPLES. */
#include "simd.h"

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
