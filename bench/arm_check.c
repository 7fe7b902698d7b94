/* The C kernels on fixed pseudo-random inputs, their outputs written to stdout as float64.
 *
 * bench/arm_check.py builds this with the kernels for the machine it runs on and for aarch64
 * (run under qemu), and compares the two outputs kernel by kernel. Each record: the kernel's name
 * (16 bytes, zero padded), the kernel's return code (int64), the count of values (int64), the
 * values (float64). */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

int rpm_backproject(const float *spec, int64_t n_loops, int64_t n_slots, int64_t n_rx, int64_t n_bins,
                    const float *tx, const float *rx, const float *cells, int64_t q_begin, int64_t q_end,
                    float inv_bin, float turns_per_m, double *out);
int rpm_group_dft(const float *spec, int64_t n_virtual, int64_t n_bins, const int32_t *group_start,
                  const int32_t *group_len, int64_t n_groups, int64_t g_max, const float *twiddle, int64_t n_nu,
                  int64_t k_lo, int64_t n_kb, int64_t vg_begin, int64_t vg_end, float *x);
int rpm_backproject_grouped(const float *x, int64_t n_vg, int64_t n_groups, int64_t n_kb, int64_t n_nu,
                            int64_t n_slots, int64_t n_rx, const float *ends, const float *inv_span,
                            const float *cells, int64_t q_begin, int64_t q_end, float inv_bin, float turns_per_m,
                            float k_lo, float nu0, float inv_dnu, double *out);
void rpm_range_prep(const float *x, int64_t r_begin, int64_t r_end, int64_t n, int64_t m, const float *w,
                    const float *g, int64_t p, float *out);
void rpm_rows_times(float *x, int64_t r_begin, int64_t r_end, int64_t m, const float *ramp);
int rpm_range_fft(const void *x, int64_t iq16, int64_t r_begin, int64_t r_end, int64_t n, int64_t m,
                  int64_t keep, const float *w, const float *g, int64_t p, const float *tw, const float *ramp,
                  float *out);
void rpm_iq_to_complex(const int16_t *src, int64_t nb, int64_t nc, int64_t nn, const int64_t *ss, float *dst,
                       const int64_t *ds, int64_t a_begin, int64_t a_end);
int rpm_synthesize(float *out, int64_t c_begin, int64_t c_end, int64_t n, const double *tx, const double *rx,
                   const double *extra, const double *a, const double *b, const float *mag, const double *psi,
                   int64_t n_paths, double carrier, double beat);

static uint64_t state = 0x9E3779B97F4A7C15ull;

/* Uniform in [lo, hi): xorshift64*, the same sequence on every machine. */
static double uniform(double lo, double hi) {
    state ^= state >> 12;
    state ^= state << 25;
    state ^= state >> 27;
    return lo + (hi - lo) * (double)((state * 2685821657736338717ull) >> 11) / 9007199254740992.0;
}

static float *floats(int64_t n, double lo, double hi) {
    float *p = malloc((size_t)n * sizeof(float));
    for (int64_t i = 0; i < n; i++) p[i] = (float)uniform(lo, hi);
    return p;
}

static void record(const char *name, int64_t code, const double *values, int64_t n) {
    char tag[16] = {0};
    strncpy(tag, name, sizeof tag - 1);
    fwrite(tag, 1, sizeof tag, stdout);
    fwrite(&code, sizeof code, 1, stdout);
    fwrite(&n, sizeof n, 1, stdout);
    fwrite(values, sizeof(double), (size_t)n, stdout);
}

static void record_floats(const char *name, int64_t code, const float *values, int64_t n) {
    double *d = malloc((size_t)n * sizeof(double));
    for (int64_t i = 0; i < n; i++) d[i] = values[i];
    record(name, code, d, n);
    free(d);
}

/* Antennas within 5 cm of the origin, cells 1-5 m away. */
static float *cells_at(int64_t q) {
    float *c = malloc((size_t)q * 3 * sizeof(float));
    for (int64_t i = 0; i < q; i++) {
        const double r = uniform(1.0, 5.0), a = uniform(-1.4, 1.4);
        c[3 * i] = (float)(r * cos(a));
        c[3 * i + 1] = (float)(r * sin(a));
        c[3 * i + 2] = (float)uniform(-0.3, 0.3);
    }
    return c;
}

static void exact(void) {
    const int64_t L = 4, S = 3, R = 8, K = 256, Q = 1000, C = L * S * R;
    float *spec = floats(C * K * 2, -1.0, 1.0), *cells = cells_at(Q);
    float *tx = malloc((size_t)C * 3 * sizeof(float)), *rx = floats(C * 3, -0.05, 0.05);
    for (int64_t l = 0; l < L; l++)          /* one TX position per (loop, slot), shared by its RX */
        for (int64_t s = 0; s < S; s++) {
            const float t[3] = {(float)uniform(-0.05, 0.05), (float)uniform(-0.05, 0.05), 0.0f};
            for (int64_t r = 0; r < R; r++) memcpy(tx + 3 * ((l * S + s) * R + r), t, sizeof t);
        }
    double *out = calloc((size_t)Q * 2, sizeof(double));
    const int code = rpm_backproject(spec, L, 1, R * S, K, tx, rx, cells, 0, Q, 40.0f, 516.0f, out);
    record("backproject", code, out, Q * 2);
    memset(out, 0, (size_t)Q * 2 * sizeof(double));
    const int shared = rpm_backproject(spec, L, S, R, K, tx, rx, cells, 0, Q, 40.0f, 516.0f, out);
    record("backproj_slots", shared, out, Q * 2);
    free(spec), free(cells), free(tx), free(rx), free(out);
}

static void grouped(void) {
    const int64_t V = 6, L = 16, K = 64, G = 2, GL = 8, NU = 16, KB = 48, Q = 700;
    float *spec = floats(L * V * K * 2, -1.0, 1.0), *w = floats(G * GL * 2 * NU, -1.0, 1.0);
    int32_t start[2] = {0, 8}, len[2] = {8, 8};
    float *x = calloc((size_t)(V * G) * KB * NU * 2, sizeof(float));
    const int dft = rpm_group_dft(spec, V, K, start, len, G, GL, w, NU, 4, KB, 0, V * G, x);
    record_floats("group_dft", dft, x, V * G * KB * NU * 2);
    float *ends = floats(V * G * 4 * 3, -0.05, 0.05), span[2] = {1.0f / 7.0f, 1.0f / 7.0f};
    float *cells = cells_at(Q);
    double *out = calloc((size_t)Q * 2, sizeof(double));
    const int code = rpm_backproject_grouped(x, V * G, G, KB, NU, 1, 3, ends, span, cells, 0, Q, 8.0f, 516.0f,
                                             4.0f, -0.5f, (float)(NU - 1), out);
    record("grouped", code, out, Q * 2);
    free(spec), free(w), free(x), free(ends), free(cells), free(out);
}

static void range(void) {
    const int64_t rows = 24, n = 256, m = 512;
    float *x = floats(rows * n * 2, -100.0, 100.0), *win = floats(n, 0.0, 1.0 / 128.0);
    float *gain = floats(3, 0.5, 1.5), *ramp = floats(m * 2, -1.0, 1.0);
    float *out = calloc((size_t)rows * m * 2, sizeof(float));
    rpm_range_prep(x, 0, rows, n, m, win, gain, 3, out);
    record_floats("range_prep", 0, out, rows * m * 2);
    rpm_rows_times(out, 0, rows, m, ramp);
    record_floats("rows_times", 0, out, rows * m * 2);
    float tw[512];
    for (int k = 0; k < 256; k++) {
        tw[2 * k] = (float)cos(-2 * 3.141592653589793 * k / m);
        tw[2 * k + 1] = (float)sin(-2 * 3.141592653589793 * k / m);
    }
    const int fused = rpm_range_fft(x, 0, 0, rows, n, m, m, win, gain, 3, tw, ramp, out);
    double code = fused;
    record("range_fft_code", fused, &code, 1);  /* 0 where AVX2 has the fused pass, else -1 */
    free(x), free(win), free(gain), free(ramp), free(out);
}

static void iq(void) {
    const int64_t A = 2, B = 3, C = 4, N = 64;
    int16_t *src = malloc((size_t)(A * B * C * N * 2) * sizeof(int16_t));
    for (int64_t i = 0; i < A * B * C * N * 2; i++) src[i] = (int16_t)uniform(-30000, 30000);
    const int64_t ss[4] = {B * C * N * 2, C * N * 2, N * 2, 2}, ds[3] = {B * C * N * 2, C * N * 2, N * 2};
    float *dst = calloc((size_t)(A * B * C * N * 2), sizeof(float));
    rpm_iq_to_complex(src, B, C, N, ss, dst, ds, 0, A);
    record_floats("iq_to_complex", 0, dst, A * B * C * N * 2);
    free(src), free(dst);
}

static void synthesis(void) {
    const int64_t C = 12, N = 256, P = 40;
    double tx[3 * 12], rx[3 * 12], extra[12], a[3 * 40], b[3 * 40], psi[40];
    float mag[40];
    for (int i = 0; i < 3 * C; i++) tx[i] = uniform(-0.05, 0.05), rx[i] = uniform(-0.05, 0.05);
    for (int i = 0; i < C; i++) extra[i] = uniform(0.0, 0.01);
    for (int i = 0; i < 3 * P; i++) a[i] = uniform(-5.0, 5.0), b[i] = a[i] + uniform(-0.01, 0.01);
    for (int i = 0; i < P; i++) mag[i] = (float)uniform(1.0, 100.0), psi[i] = uniform(-0.5, 0.5);
    float *out = calloc((size_t)C * N * 2, sizeof(float));
    const int code = rpm_synthesize(out, 0, C, N, tx, rx, extra, a, b, mag, psi, P, 257.0, 0.4);
    record_floats("synthesize", code, out, C * N * 2);
    free(out);
}

int main(void) {
    exact();
    grouped();
    range();
    iq();
    synthesis();
    return 0;
}
