/* ptx_vexpf.h: expf four at a time, with the C library's bits
 * (ptx_vexpf.c). */
#ifndef PTX_VEXPF_H
#define PTX_VEXPF_H

/* How ptxv_expf4 computes: glibc's forms with or without fused
 * multiply-adds, or by calling expf(). */
enum { PTXV_EXPF_LIBM, PTXV_EXPF_PLAIN, PTXV_EXPF_FUSED };

/* The form that reproduces this process's expf() on this CPU, found by
 * trying them (a few microseconds); PTXV_EXPF_LIBM when none does. */
int ptxv_expf_form(void);

/* out[i] = expf(x[i]) for i < 4, by the given form. */
void ptxv_expf4(int form, const float *x, float *out);
/* The same for i < 8: the bits of two ptxv_expf4 calls, in fewer steps
 * where the form allows (the fused one, four doubles to a register). */
void ptxv_expf8(int form, const float *x, float *out);

#endif
