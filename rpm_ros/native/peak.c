/* The cores' floating-point peak, for the roofline of docs/performance.md: independent chains of
 * fused multiply-adds on VW float lanes (AVX-512 or AVX2; scalar without), long enough to hide the
 * FMA latency, so that the loop runs at the FMA units' throughput. */
#include "simd.h"

#define CHAINS 12

/* Run `iterations` rounds of CHAINS vector FMAs; returns the float operations done (2 per lane per
 * FMA). The result of the chains is written to `sink` so that the compiler keeps them. */
double rpm_fma_peak(int64_t iterations, float *sink) {
#ifdef VW
    vf acc[CHAINS];
    const vf a = v_set(0.999999f), b = v_set(1e-7f);
    for (int c = 0; c < CHAINS; c++) acc[c] = v_set((float)c);
    for (int64_t i = 0; i < iterations; i++)
        for (int c = 0; c < CHAINS; c++) acc[c] = v_fma(acc[c], a, b);
    vf total = acc[0];
    for (int c = 1; c < CHAINS; c++) total = v_add(total, acc[c]);
    v_store(sink, total);
    return 2.0 * VW * CHAINS * (double)iterations;
#else
    float acc[CHAINS];
    for (int c = 0; c < CHAINS; c++) acc[c] = (float)c;
    for (int64_t i = 0; i < iterations; i++)
        for (int c = 0; c < CHAINS; c++) acc[c] = fmaf(acc[c], 0.999999f, 1e-7f);
    float total = 0.0f;
    for (int c = 0; c < CHAINS; c++) total += acc[c];
    sink[0] = total;
    return 2.0 * CHAINS * (double)iterations;
#endif
}
