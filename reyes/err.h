/* err.h: error values for the renderer.
 *
 * Fallible functions return 0 or a negative RY_E* code and, on failure, fill
 * a caller-owned ry_err with one line that names the file and place and says
 * what is wrong.  There is no global error state.  A NULL ry_err is allowed
 * and simply loses the message. */
#ifndef RY_ERR_H
#define RY_ERR_H

#ifdef __cplusplus
extern "C" {
#endif

enum {
    RY_OK = 0,
    RY_EIO = -1,      /* file cannot be opened, read or written */
    RY_EPARSE = -2,   /* syntax error in a scene file */
    RY_EINVAL = -3,   /* a value is out of range or inconsistent */
    RY_ENOMEM = -4,   /* allocation failed or a size is absurd */
    RY_EUNSUP = -5,   /* well-formed but not supported */
    RY_EINTERNAL = -6 /* a library we call failed unexpectedly */
};

typedef struct ry_err {
    int code;
    char msg[512];
} ry_err;

/* Formats the message into e (if not NULL) and returns code. */
int ry_errf(ry_err *e, int code, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));

#ifdef __cplusplus
}
#endif

#endif
