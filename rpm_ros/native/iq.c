#include <stdint.h>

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
