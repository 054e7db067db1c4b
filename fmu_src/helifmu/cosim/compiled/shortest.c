/*
 * The shortest decimal form of a double that reads back as the same double, as Python's repr
 * writes it ("0.1", "1e-05", "1.7976931348623157e+308", "5e-324", "-0.0", "nan", "inf"):
 * Ulf Adams' Ryu (PLDI 2018), an exact method with 128-bit products. The two tables of
 * 125-bit powers of 5 (ryu_tables.h) are computed exactly by helifmu.cosim.compiled (Python integers)
 * when the library is compiled.
 */
#include <stdint.h>

#include "ryu_tables.h"   /* RYU_POW5_INV_SPLIT[342][2], RYU_POW5_SPLIT[326][2]: {low, high} 64 bits */

#define RYU_POW5_INV_BITCOUNT 125
#define RYU_POW5_BITCOUNT 125

typedef unsigned __int128 ryu_u128;

static inline uint32_t ryu_pow5bits(int32_t e) { return (uint32_t)(((e * 1217359) >> 19) + 1); }
static inline uint32_t ryu_log10_pow2(int32_t e) { return (uint32_t)((e * 78913) >> 18); }
static inline uint32_t ryu_log10_pow5(int32_t e) { return (uint32_t)((e * 732923) >> 20); }

static inline uint32_t ryu_pow5_factor(uint64_t v)
{
    uint32_t count = 0;
    while (v > 0 && v % 5 == 0) {
        v /= 5;
        count++;
    }
    return count;
}

static inline int ryu_multiple_of_pow5(uint64_t v, uint32_t p) { return ryu_pow5_factor(v) >= p; }
static inline int ryu_multiple_of_pow2(uint64_t v, uint32_t p) { return p < 64 && (v & ((1ull << p) - 1)) == 0; }

static inline uint64_t ryu_mul_shift(uint64_t m, const uint64_t *mul, int32_t j)
{
    ryu_u128 b0 = (ryu_u128)m * mul[0];
    ryu_u128 b2 = (ryu_u128)m * mul[1];
    return (uint64_t)(((b0 >> 64) + b2) >> (j - 64));
}

/* One digit removed from vr, vp and vm (the bounds' digits are known to differ, or vm's is a
   zero), noting whether those removed before from vr were all zeros and which was the last. */
static inline void ryu_remove_digit(uint64_t *vr, uint64_t *vp, uint64_t *vm, int *vr_trailing_zeros,
                                    uint8_t *last_removed, int32_t *removed)
{
    *vr_trailing_zeros &= *last_removed == 0;
    *last_removed = (uint8_t)(*vr % 10);
    *vr /= 10;
    *vp /= 10;
    *vm /= 10;
    ++*removed;
}

/* The shortest digits of a finite positive double's bits: value = *digits x 10^*exponent. */
static void ryu_d2d(uint64_t mantissa, uint32_t exponent, uint64_t *digits, int32_t *exp10)
{
    int32_t e2;
    uint64_t m2;
    if (exponent == 0) {
        e2 = 1 - 1023 - 52 - 2;
        m2 = mantissa;
    } else {
        e2 = (int32_t)exponent - 1023 - 52 - 2;
        m2 = (1ull << 52) | mantissa;
    }
    const int even = (m2 & 1) == 0, accept_bounds = even;
    const uint64_t mv = 4 * m2;
    const uint32_t mm_shift = mantissa != 0 || exponent <= 1;
    uint64_t vr, vp, vm;
    int32_t e10;
    int vm_trailing_zeros = 0, vr_trailing_zeros = 0;
    if (e2 >= 0) {
        const uint32_t q = ryu_log10_pow2(e2) - (e2 > 3);
        e10 = (int32_t)q;
        const int32_t k = RYU_POW5_INV_BITCOUNT + (int32_t)ryu_pow5bits((int32_t)q) - 1;
        const int32_t i = -e2 + (int32_t)q + k;
        vr = ryu_mul_shift(4 * m2, RYU_POW5_INV_SPLIT[q], i);
        vp = ryu_mul_shift(4 * m2 + 2, RYU_POW5_INV_SPLIT[q], i);
        vm = ryu_mul_shift(4 * m2 - 1 - mm_shift, RYU_POW5_INV_SPLIT[q], i);
        if (q <= 21) {
            if (mv % 5 == 0)
                vr_trailing_zeros = ryu_multiple_of_pow5(mv, q);
            else if (accept_bounds)
                vm_trailing_zeros = ryu_multiple_of_pow5(mv - 1 - mm_shift, q);
            else
                vp -= ryu_multiple_of_pow5(mv + 2, q);
        }
    } else {
        const uint32_t q = ryu_log10_pow5(-e2) - (-e2 > 1);
        e10 = (int32_t)q + e2;
        const int32_t i = -e2 - (int32_t)q;
        const int32_t k = (int32_t)ryu_pow5bits(i) - RYU_POW5_BITCOUNT;
        const int32_t j = (int32_t)q - k;
        vr = ryu_mul_shift(4 * m2, RYU_POW5_SPLIT[i], j);
        vp = ryu_mul_shift(4 * m2 + 2, RYU_POW5_SPLIT[i], j);
        vm = ryu_mul_shift(4 * m2 - 1 - mm_shift, RYU_POW5_SPLIT[i], j);
        if (q <= 1) {
            vr_trailing_zeros = 1;
            if (accept_bounds)
                vm_trailing_zeros = mm_shift == 1;
            else
                --vp;
        } else if (q < 63) {
            vr_trailing_zeros = ryu_multiple_of_pow2(mv, q);
        }
    }
    int32_t removed = 0;
    uint8_t last_removed = 0;
    uint64_t output;
    if (vm_trailing_zeros || vr_trailing_zeros) {
        for (;;) {
            const uint64_t vp10 = vp / 10, vm10 = vm / 10;
            if (vp10 <= vm10)
                break;
            vm_trailing_zeros &= vm % 10 == 0;
            ryu_remove_digit(&vr, &vp, &vm, &vr_trailing_zeros, &last_removed, &removed);
        }
        if (vm_trailing_zeros)
            while (vm % 10 == 0)
                ryu_remove_digit(&vr, &vp, &vm, &vr_trailing_zeros, &last_removed, &removed);
        if (vr_trailing_zeros && last_removed == 5 && vr % 2 == 0)
            last_removed = 4;   /* exactly halfway: round to even */
        output = vr + ((vr == vm && (!accept_bounds || !vm_trailing_zeros)) || last_removed >= 5);
    } else {
        int round_up = 0;
        const uint64_t vp100 = vp / 100, vm100 = vm / 100;
        if (vp100 > vm100) {   /* two digits at once, the common case (as Ryu's d2s.c) */
            const uint64_t vr100 = vr / 100;
            round_up = (uint32_t)(vr - 100 * vr100) >= 50;
            vr = vr100;
            vp = vp100;
            vm = vm100;
            removed += 2;
        }
        for (;;) {
            const uint64_t vp10 = vp / 10, vm10 = vm / 10;
            if (vp10 <= vm10)
                break;
            const uint64_t vr10 = vr / 10;
            const uint32_t vr_mod = (uint32_t)(vr % 10);
            round_up = vr_mod >= 5;
            vr = vr10;
            vp = vp10;
            vm = vm10;
            ++removed;
        }
        output = vr + (vr == vm || round_up);
    }
    *digits = output;
    *exp10 = e10 + removed;
}

/* x as Python's repr writes it, into out (at least 25 bytes); the length. */
static int shortest(double x, char *out)
{
    uint64_t bits;
    memcpy(&bits, &x, sizeof bits);
    const int sign = (int)(bits >> 63);
    const uint64_t mantissa = bits & ((1ull << 52) - 1);
    const uint32_t exponent = (uint32_t)((bits >> 52) & 0x7ff);
    char *p = out;
    if (exponent == 0x7ff) {
        if (mantissa)
            return (int)(memcpy(out, "nan", 3), 3);
        if (sign)
            *p++ = '-';
        memcpy(p, "inf", 3);
        return (int)(p - out) + 3;
    }
    if (sign)
        *p++ = '-';
    if (exponent == 0 && mantissa == 0) {
        memcpy(p, "0.0", 3);
        return (int)(p - out) + 3;
    }
    uint64_t digits;
    int32_t e10;
    ryu_d2d(mantissa, exponent, &digits, &e10);
    static const char pairs[] =
        "00010203040506070809101112131415161718192021222324252627282930313233343536373839"
        "40414243444546474849505152535455565758596061626364656667686970717273747576777879"
        "8081828384858687888990919293949596979899";
    char d[24];
    int n = 0;
    uint32_t v;
    if (digits >> 32) {   /* 10 to 17 digits: the last 8, then the rest, in 32-bit arithmetic */
        const uint64_t q = digits / 100000000;
        const uint32_t low = (uint32_t)(digits - 100000000 * q);
        const uint32_t c = low % 10000, b = low / 10000;   /* two halves of 4 digits, independent */
        const uint32_t c0 = c % 100, c1 = c / 100, b0 = b % 100, b1 = b / 100;
        d[0] = pairs[2 * c0 + 1];
        d[1] = pairs[2 * c0];
        d[2] = pairs[2 * c1 + 1];
        d[3] = pairs[2 * c1];
        d[4] = pairs[2 * b0 + 1];
        d[5] = pairs[2 * b0];
        d[6] = pairs[2 * b1 + 1];
        d[7] = pairs[2 * b1];
        n = 8;
        v = (uint32_t)q;
    } else {
        v = (uint32_t)digits;
    }
    while (v >= 100) {   /* two digits at a time, reversed */
        const uint32_t r = v % 100;
        v /= 100;
        d[n++] = pairs[2 * r + 1];
        d[n++] = pairs[2 * r];
    }
    if (v >= 10) {
        d[n++] = pairs[2 * v + 1];
        d[n++] = pairs[2 * v];
    } else {
        d[n++] = (char)('0' + v);
    }
    const int decpt = e10 + n;   /* value = 0.d1d2...dn x 10^decpt */
    if (decpt > -4 && decpt <= 16) {   /* as repr: fixed notation from 1e-4 to below 1e16 */
        if (decpt <= 0) {
            *p++ = '0';
            *p++ = '.';
            for (int i = 0; i < -decpt; i++)
                *p++ = '0';
            for (int i = n - 1; i >= 0; i--)
                *p++ = d[i];
        } else if (decpt >= n) {
            for (int i = n - 1; i >= 0; i--)
                *p++ = d[i];
            for (int i = n; i < decpt; i++)
                *p++ = '0';
            *p++ = '.';
            *p++ = '0';
        } else {
            for (int i = n - 1; i >= 0; i--) {
                *p++ = d[i];
                if (n - i == decpt)
                    *p++ = '.';
            }
        }
        return (int)(p - out);
    }
    *p++ = d[n - 1];
    if (n > 1) {
        *p++ = '.';
        for (int i = n - 2; i >= 0; i--)
            *p++ = d[i];
    }
    int e = decpt - 1;
    *p++ = 'e';
    *p++ = e < 0 ? '-' : '+';
    if (e < 0)
        e = -e;
    if (e >= 100) {
        *p++ = (char)('0' + e / 100);
        e %= 100;
        *p++ = (char)('0' + e / 10);
        *p++ = (char)('0' + e % 10);
    } else {
        *p++ = (char)('0' + e / 10);
        *p++ = (char)('0' + e % 10);
    }
    return (int)(p - out);
}
