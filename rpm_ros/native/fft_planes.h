/* The radix-2 FFT on planes, written once for a vector type: fft8.h includes it for __m256 (eight sequences
 * a vector, names ending in 8) and, with AVX-512, for __m512 (sixteen, names ending in 16). FFT_VEC is the
 * vector type and FFT_NAME(x) the name of x for it; the arithmetic is GCC's vector operators (a * b + c
 * contracts to an FMA), a scalar operand broadcast. No include guard: included once per type. */

/* (r, i) *= (wr + j wi) on every lane. */
static inline void FFT_NAME(cmul_by)(FFT_VEC *r, FFT_VEC *i, float wr, float wi) {
    const FFT_VEC t = *r * wr - *i * wi;
    *i = *r * wi + *i * wr;
    *r = t;
}
/* (a, b) := (a + b, a - b) on every lane of complex values. */
static inline void FFT_NAME(butterfly)(FFT_VEC *ar, FFT_VEC *ai, FFT_VEC *br, FFT_VEC *bi) {
    const FFT_VEC r = *ar, i = *ai;
    *ar = r + *br; *ai = i + *bi;
    *br = r - *br; *bi = i - *bi;
}
/* In place, the FFT of m planes (one vector holds a sample of each sequence) given in bit-reversed order:
 * the first two radix-2 stages at once (twiddles 1 and -j), then the butterflies with tw[k] = exp(-j 2 pi k / m)
 * two stages at a time (each four values loaded and stored once), the last alone where their number is odd. */
static inline void FFT_NAME(fft_planes)(FFT_VEC *re, FFT_VEC *im, int64_t m, const float *tw) {
    for (int64_t a = 0; a < m; a += 4) {      /* the first two stages at once: twiddles 1 and -j */
        const FFT_VEC t0r = re[a] + re[a + 1], t0i = im[a] + im[a + 1];
        const FFT_VEC t1r = re[a] - re[a + 1], t1i = im[a] - im[a + 1];
        const FFT_VEC t2r = re[a + 2] + re[a + 3], t2i = im[a + 2] + im[a + 3];
        const FFT_VEC t3r = re[a + 2] - re[a + 3], t3i = im[a + 2] - im[a + 3];
        re[a] = t0r + t2r; im[a] = t0i + t2i;
        re[a + 2] = t0r - t2r; im[a + 2] = t0i - t2i;
        re[a + 1] = t1r + t3i; im[a + 1] = t1i - t3r;    /* t1 + (-j) t3 */
        re[a + 3] = t1r - t3i; im[a + 3] = t1i + t3r;
    }
    int64_t half = 4;
    for (; 4 * half <= m; half *= 4) {              /* two stages at once (half, 2 half): four values in registers */
        const int64_t step = m / (2 * half);
        for (int64_t start = 0; start < m; start += 4 * half)
            for (int64_t k = 0; k < half; k++) {
                const int64_t a0 = start + k, a1 = a0 + half, a2 = a1 + half, a3 = a2 + half;
                FFT_VEC r0 = re[a0], i0 = im[a0], r1 = re[a1], i1 = im[a1];
                FFT_VEC r2 = re[a2], i2 = im[a2], r3 = re[a3], i3 = im[a3];
                FFT_NAME(cmul_by)(&r1, &i1, tw[2 * k * step], tw[2 * k * step + 1]);      /* stage half */
                FFT_NAME(cmul_by)(&r3, &i3, tw[2 * k * step], tw[2 * k * step + 1]);
                FFT_NAME(butterfly)(&r0, &i0, &r1, &i1);
                FFT_NAME(butterfly)(&r2, &i2, &r3, &i3);
                const float wr = tw[k * step], wi = tw[k * step + 1];    /* stage 2 half: exp(-j pi k / 2 half) */
                FFT_NAME(cmul_by)(&r2, &i2, wr, wi);
                FFT_NAME(cmul_by)(&r3, &i3, wi, -wr);                    /* the twiddle of k + half: -j times */
                FFT_NAME(butterfly)(&r0, &i0, &r2, &i2);
                FFT_NAME(butterfly)(&r1, &i1, &r3, &i3);
                re[a0] = r0; im[a0] = i0; re[a1] = r1; im[a1] = i1;
                re[a2] = r2; im[a2] = i2; re[a3] = r3; im[a3] = i3;
            }
    }
    if (half < m) {                                 /* an odd number of stages: the last alone */
        for (int64_t k = 0; k < half; k++) {
            FFT_VEC ra = re[k], ia = im[k], rb = re[k + half], ib = im[k + half];
            FFT_NAME(cmul_by)(&rb, &ib, tw[2 * k], tw[2 * k + 1]);
            FFT_NAME(butterfly)(&ra, &ia, &rb, &ib);
            re[k] = ra; im[k] = ia; re[k + half] = rb; im[k + half] = ib;
        }
    }
}
