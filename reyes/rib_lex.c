/* rib_lex.c: ASCII RIB tokens, with gzip input through zlib.
 * SPDX-License-Identifier: Apache-2.0
 *
 * The lexer reads the caller's bytes in place (they need not be
 * NUL-terminated) or, for gzip input, its own inflated copy in `buf`.  `p`
 * walks them; `line` and `col` always describe the byte at `p`.  Decoded strings
 * go into `scratch`, which grows as needed and is reused by every token,
 * which is why token text is only valid until the next call. */
#include "rib_lex.h"

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <zlib.h>

/* More than this after inflating is treated as a decompression bomb. */
#define MAX_INFLATED ((size_t)1 << 30)

struct ryi_lex {
    const char *file;
    char *buf; /* inflated input, owned; NULL when reading the caller's bytes */
    size_t len;
    const char *p, *end;
    int line, col;
    char *scratch;
    size_t cap;
};

static int inflate_all(const char *file, const unsigned char *in, size_t len, char **out,
                       size_t *outlen, ry_err *err)
{
    z_stream z;
    memset(&z, 0, sizeof z);
    if (inflateInit2(&z, 15 + 32) != Z_OK)
        return ry_errf(err, RY_EINTERNAL, "%s: cannot start zlib", file);
    size_t cap = len * 4 + 4096, n = 0;
    char *buf = malloc(cap);
    int rc = RY_OK;
    if (!buf) {
        inflateEnd(&z);
        return ry_errf(err, RY_ENOMEM, "%s: out of memory", file);
    }
    z.next_in = (unsigned char *)in;
    size_t left = len;
    for (;;) {
        if (n == cap) {
            if (cap >= MAX_INFLATED) {
                rc = ry_errf(err, RY_ENOMEM, "%s: gzip data inflates past %zu bytes", file,
                             MAX_INFLATED);
                break;
            }
            size_t ncap = cap * 2 > MAX_INFLATED ? MAX_INFLATED : cap * 2;
            char *nb = realloc(buf, ncap);
            if (!nb) {
                rc = ry_errf(err, RY_ENOMEM, "%s: out of memory inflating", file);
                break;
            }
            buf = nb;
            cap = ncap;
        }
        /* zlib counts in uInt: feed huge inputs in slices. */
        if (z.avail_in == 0 && left > 0) {
            z.avail_in = left > (1u << 30) ? (1u << 30) : (uInt)left;
            left -= z.avail_in;
        }
        z.next_out = (unsigned char *)buf + n;
        z.avail_out = (uInt)((cap - n) > (1u << 30) ? (1u << 30) : (cap - n));
        uInt before = z.avail_out;
        int zr = inflate(&z, Z_NO_FLUSH);
        n += before - z.avail_out;
        if (zr == Z_STREAM_END) {
            /* gzip allows several members back to back (cat a.gz b.gz). */
            if (z.avail_in == 0 && left == 0)
                break;
            if (inflateReset(&z) != Z_OK) {
                rc = ry_errf(err, RY_EINTERNAL, "%s: zlib reset failed", file);
                break;
            }
            continue;
        }
        if (zr == Z_BUF_ERROR && z.avail_in == 0 && left == 0) {
            rc = ry_errf(err, RY_EPARSE, "%s: truncated gzip data", file);
            break;
        }
        if (zr != Z_OK && zr != Z_BUF_ERROR) {
            rc = ry_errf(err, RY_EPARSE, "%s: corrupt gzip data (%s)", file,
                         z.msg ? z.msg : "inflate failed");
            break;
        }
    }
    inflateEnd(&z);
    if (rc != RY_OK) {
        free(buf);
        return rc;
    }
    *out = buf;
    *outlen = n;
    return RY_OK;
}

int ryi_lex_new(const char *file, const char *data, size_t len, ryi_lex **out, ry_err *err)
{
    ryi_lex *lx = calloc(1, sizeof *lx);
    if (!lx)
        return ry_errf(err, RY_ENOMEM, "%s: out of memory", file);
    lx->file = file;
    const unsigned char *u = (const unsigned char *)data;
    if (len >= 2 && u[0] == 0x1f && u[1] == 0x8b) {
        int rc = inflate_all(file, u, len, &lx->buf, &lx->len, err);
        if (rc != RY_OK) {
            free(lx);
            return rc;
        }
        lx->p = lx->buf;
    } else {
        lx->p = data; /* borrowed: a RIB can be large, and it is only read */
        lx->len = len;
    }
    lx->end = lx->p + lx->len;
    lx->line = lx->col = 1;
    *out = lx;
    return RY_OK;
}

void ryi_lex_free(ryi_lex *lx)
{
    if (!lx)
        return;
    free(lx->buf);
    free(lx->scratch);
    free(lx);
}

const char *ryi_lex_file(const ryi_lex *lx) { return lx->file; }

static void advance(ryi_lex *lx)
{
    if (*lx->p == '\n') {
        lx->line++;
        lx->col = 1;
    } else {
        lx->col++;
    }
    lx->p++;
}

static int push(ryi_lex *lx, size_t *n, char c, ry_err *err)
{
    if (*n + 1 >= lx->cap) {
        size_t ncap = lx->cap ? lx->cap * 2 : 256;
        char *ns = realloc(lx->scratch, ncap);
        if (!ns)
            return ry_errf(err, RY_ENOMEM, "%s:%d:%d: out of memory", lx->file, lx->line, lx->col);
        lx->scratch = ns;
        lx->cap = ncap;
    }
    lx->scratch[(*n)++] = c;
    return RY_OK;
}

static int is_delim(char c)
{
    return c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == '\f' || c == '\v' ||
           c == '[' || c == ']' || c == '"' || c == '#';
}

static int is_digit(char c) { return c >= '0' && c <= '9'; }
static int is_ident(char c)
{
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || c == '_' || is_digit(c);
}

static int lex_string(ryi_lex *lx, ryi_token *tok, ry_err *err)
{
    size_t n = 0;
    advance(lx); /* opening quote */
    for (;;) {
        if (lx->p >= lx->end)
            return ry_errf(err, RY_EPARSE, "%s:%d:%d: unterminated string (expected '\"', got end of file)",
                           lx->file, tok->line, tok->col);
        char c = *lx->p;
        if (c == '"') {
            advance(lx);
            break;
        }
        if (c == '\0')
            return ry_errf(err, RY_EPARSE, "%s:%d:%d: a NUL byte in this string (a name or path "
                           "would end there)", lx->file, tok->line, tok->col);
        if (c != '\\') {
            int rc = push(lx, &n, c, err);
            if (rc)
                return rc;
            advance(lx);
            continue;
        }
        advance(lx);
        if (lx->p >= lx->end)
            continue; /* reported as unterminated above */
        c = *lx->p;
        char v;
        switch (c) {
        case 'n': v = '\n'; break;
        case 't': v = '\t'; break;
        case 'r': v = '\r'; break;
        case 'b': v = '\b'; break;
        case 'f': v = '\f'; break;
        case '\n': /* a backslash-newline continues the string */
            advance(lx);
            continue;
        default:
            if (c >= '0' && c <= '7') {
                int o = 0;
                for (int k = 0; k < 3 && lx->p < lx->end && *lx->p >= '0' && *lx->p <= '7'; k++) {
                    o = o * 8 + (*lx->p - '0');
                    advance(lx);
                }
                if ((o & 0xff) == 0)
                    return ry_errf(err, RY_EPARSE, "%s:%d:%d: a \\0 escape in this string (a "
                                   "name or path would end there)", lx->file, tok->line, tok->col);
                int rc = push(lx, &n, (char)(o & 0xff), err);
                if (rc)
                    return rc;
                continue;
            }
            v = c; /* \\, \" and unknown escapes stand for themselves */
        }
        int rc = push(lx, &n, v, err);
        if (rc)
            return rc;
        advance(lx);
    }
    int rc = push(lx, &n, '\0', err);
    if (rc)
        return rc;
    tok->kind = RYI_TK_STRING;
    tok->text = lx->scratch;
    tok->len = n - 1;
    return RY_OK;
}

/* [+-] digits [. digits] [(e|E) [+-] digits], with digits allowed on
 * either side of the point but not both missing. */
static int lex_number(ryi_lex *lx, ryi_token *tok, ry_err *err)
{
    const char *s = lx->p, *q = s;
    if (q < lx->end && (*q == '+' || *q == '-'))
        q++;
    int digits = 0;
    while (q < lx->end && is_digit(*q))
        q++, digits++;
    if (q < lx->end && *q == '.') {
        q++;
        while (q < lx->end && is_digit(*q))
            q++, digits++;
    }
    int ok = digits > 0;
    if (ok && q < lx->end && (*q == 'e' || *q == 'E')) {
        q++;
        if (q < lx->end && (*q == '+' || *q == '-'))
            q++;
        int ed = 0;
        while (q < lx->end && is_digit(*q))
            q++, ed++;
        ok = ed > 0;
    }
    if (ok && q < lx->end && !is_delim(*q))
        ok = 0;
    if (!ok) {
        const char *e = s;
        while (e < lx->end && !is_delim(*e) && e - s < 40)
            e++;
        return ry_errf(err, RY_EPARSE, "%s:%d:%d: expected a number, got '%.*s'", lx->file,
                       tok->line, tok->col, (int)(e - s), s);
    }
    char tmp[128];
    size_t n = (size_t)(q - s);
    if (n >= sizeof tmp)
        return ry_errf(err, RY_EPARSE, "%s:%d:%d: number too long", lx->file, tok->line, tok->col);
    memcpy(tmp, s, n);
    tmp[n] = 0;
    errno = 0;
    double v = strtod(tmp, NULL);
    if (errno == ERANGE && (v > 1 || v < -1))
        return ry_errf(err, RY_EPARSE, "%s:%d:%d: number %s is out of range", lx->file, tok->line,
                       tok->col, tmp);
    if (errno == ERANGE)
        v = 0; /* underflow: denormals and below are zero for our purposes */
    while (lx->p < q)
        advance(lx);
    tok->kind = RYI_TK_NUMBER;
    tok->num = v;
    return RY_OK;
}

int ryi_lex_next(ryi_lex *lx, ryi_token *tok, ry_err *err)
{
    memset(tok, 0, sizeof *tok);
    for (;;) {
        while (lx->p < lx->end && (*lx->p == ' ' || *lx->p == '\t' || *lx->p == '\n' ||
                                   *lx->p == '\r' || *lx->p == '\f' || *lx->p == '\v'))
            advance(lx);
        if (lx->p < lx->end && *lx->p == '#') {
            /* '#' comments and '##' structure comments alike: nothing in a
             * structure comment changes the scene. */
            while (lx->p < lx->end && *lx->p != '\n')
                advance(lx);
            continue;
        }
        break;
    }
    tok->line = lx->line;
    tok->col = lx->col;
    if (lx->p >= lx->end) {
        tok->kind = RYI_TK_EOF;
        return RY_OK;
    }
    char c = *lx->p;
    if (c == '[') {
        tok->kind = RYI_TK_LBRACK;
        advance(lx);
        return RY_OK;
    }
    if (c == ']') {
        tok->kind = RYI_TK_RBRACK;
        advance(lx);
        return RY_OK;
    }
    if (c == '"')
        return lex_string(lx, tok, err);
    if (is_digit(c) || c == '.' || c == '+' || c == '-')
        return lex_number(lx, tok, err);
    if ((c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || c == '_') {
        const char *s = lx->p;
        while (lx->p < lx->end && is_ident(*lx->p))
            advance(lx);
        if (lx->p < lx->end && !is_delim(*lx->p)) {
            char ch = *lx->p;
            return ry_errf(err, RY_EPARSE, "%s:%d:%d: expected a request name, got '%.*s%c'",
                           lx->file, tok->line, tok->col, (int)(lx->p - s > 40 ? 40 : lx->p - s),
                           s, ch >= 32 && ch < 127 ? ch : '?');
        }
        tok->kind = RYI_TK_NAME;
        tok->text = s;
        tok->len = (size_t)(lx->p - s);
        return RY_OK;
    }
    if ((unsigned char)c >= 0x80)
        return ry_errf(err, RY_EUNSUP,
                       "%s:%d:%d: binary RIB encoding (byte 0x%02x) is not supported; "
                       "convert the file to ASCII RIB",
                       lx->file, tok->line, tok->col, (unsigned char)c);
    if (c >= 32 && c < 127)
        return ry_errf(err, RY_EPARSE, "%s:%d:%d: expected a request, number, string or array, got '%c'",
                       lx->file, tok->line, tok->col, c);
    return ry_errf(err, RY_EPARSE, "%s:%d:%d: unexpected control byte 0x%02x", lx->file, tok->line,
                   tok->col, (unsigned char)c);
}

const char *ryi_tk_describe(const ryi_token *tok, char *buf, size_t n)
{
    switch (tok->kind) {
    case RYI_TK_EOF: snprintf(buf, n, "end of file"); break;
    case RYI_TK_NAME: snprintf(buf, n, "request %.*s", (int)(tok->len > 60 ? 60 : tok->len), tok->text); break;
    case RYI_TK_STRING: snprintf(buf, n, "string \"%.40s%s\"", tok->text, tok->len > 40 ? "..." : ""); break;
    case RYI_TK_NUMBER: snprintf(buf, n, "number %g", tok->num); break;
    case RYI_TK_LBRACK: snprintf(buf, n, "'['"); break;
    case RYI_TK_RBRACK: snprintf(buf, n, "']'"); break;
    }
    return buf;
}
