/* textfile.c: read a text scene file whole (textfile.h). */
#include <errno.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "textfile.h"

/* The 1-based line and column of byte `at` of buf. */
static void place_of(const char *buf, size_t at, int *line, int *col)
{
    long l = 1;
    size_t start = 0;
    for (const char *p = buf; (p = memchr(p, '\n', (size_t)(buf + at - p))); p++) {
        l++;
        start = (size_t)(p - buf) + 1;
    }
    *line = l > INT32_MAX ? INT32_MAX : (int)l;
    *col = at - start >= INT32_MAX ? INT32_MAX : (int)(at - start) + 1;
}

char *ry_text_read(const char *path, const char *where, size_t *len, ry_err *err)
{
    if (!where)
        where = "";
    FILE *f = fopen(path, "rb");
    if (!f) {
        ry_errf(err, RY_EIO, "%scannot open \"%s\": %s", where, path, strerror(errno));
        return NULL;
    }
    size_t cap = 1 << 16, n = 0, scanned = 0;
    int gzip = -1; /* not known until two bytes are in */
    char *buf = malloc(cap), *nul = NULL;
    while (buf && !nul) {
        if (n == cap) {
            char *nb = cap < SIZE_MAX / 2 ? realloc(buf, cap * 2) : NULL;
            if (!nb) {
                free(buf);
                buf = NULL;
                break;
            }
            buf = nb;
            cap *= 2;
        }
        size_t got = fread(buf + n, 1, cap - n, f);
        if (got == 0)
            break;
        n += got;
        if (gzip < 0 && n >= 2)
            gzip = (unsigned char)buf[0] == 0x1f && (unsigned char)buf[1] == 0x8b;
        if (gzip == 0) {
            nul = memchr(buf + scanned, '\0', n - scanned);
            scanned = n;
        }
    }
    if (gzip < 0 && buf && n == 1 && buf[0] == '\0')
        nul = buf;
    int bad = !nul && ferror(f), why = errno;
    fclose(f);
    if (!buf) {
        ry_errf(err, RY_ENOMEM, "%sout of memory reading \"%s\"", where, path);
        return NULL;
    }
    if (nul) {
        int line, col;
        place_of(buf, (size_t)(nul - buf), &line, &col);
        free(buf);
        ry_errf(err, RY_EPARSE, "%s%s:%d:%d: a NUL byte: this is not a text file (RIB and OBJ "
                "scenes are text; binary RIB is not supported)", where, path, line, col);
        return NULL;
    }
    if (bad) {
        free(buf);
        ry_errf(err, RY_EIO, "%scannot read \"%s\": %s", where, path, strerror(why));
        return NULL;
    }
    *len = n;
    return buf;
}
