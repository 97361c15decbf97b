/* ptx_half.c: half floats as the public Ptex library converts them
 * (format section 15).  half -> float is exact; float -> half rounds half
 * up on the magnitude and drops the sign of zero, which is not IEEE
 * round-to-nearest-even: reductions and averages depend on it. */
#include <math.h>
#include <string.h>

#include "ptx_int.h"

float ptx_half_to_float(uint16_t h)
{
    uint32_t sign = (uint32_t)(h & 0x8000) << 16;
    uint32_t exp = (h >> 10) & 0x1f, mant = h & 0x3ff, bits;
    if (exp == 0) {
        if (mant == 0) {
            bits = sign;
        } else {
            /* denormal: renormalise */
            int e = -1;
            do {
                e++;
                mant <<= 1;
            } while (!(mant & 0x400));
            mant &= 0x3ff;
            bits = sign | (uint32_t)(127 - 15 - e) << 23 | mant << 13;
        }
    } else if (exp == 31) {
        bits = sign | 0x7f800000u | mant << 13;
    } else {
        bits = sign | (exp - 15 + 127) << 23 | mant << 13;
    }
    float f;
    memcpy(&f, &bits, 4);
    return f;
}

uint16_t ptx_float_to_half(float f)
{
    uint32_t bits;
    memcpy(&bits, &f, 4);
    if ((bits & 0x7fffffffu) == 0)
        return 0;
    uint32_t sign = (bits >> 16) & 0x8000;
    int exp32 = (int)((bits >> 23) & 0xff);
    uint32_t mant = bits & 0x7fffff;
    if (exp32 == 0xff)
        return (uint16_t)(sign | 0x7c00 | (mant >> 13));
    int e = exp32 - 127 + 15;
    if (e >= 1 && e <= 30)
        return (uint16_t)(((sign | (uint32_t)e << 10) + ((mant + 0x1000) >> 13)) & 0xffff);
    if (e <= 0)
        return (uint16_t)(sign | (uint32_t)(int)(fabs((double)f) * 16777216.0 + 0.5));
    return (uint16_t)(sign | 0x7c00);
}
