/* json.c: see json.h.  A recursive-descent parser over a bounded buffer;
 * nesting depth is limited so hostile input cannot exhaust the stack. */
#include "json.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define JSON_MAX_DEPTH 1000

typedef struct parser {
    const char *s, *p, *end;
    char *err;
    size_t errlen;
    int failed;
} parser;

static void fail(parser *ps, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
static void fail(parser *ps, const char *fmt, ...)
{
    if (ps->failed)
        return;
    ps->failed = 1;
    if (!ps->err || !ps->errlen)
        return;
    int line = 1, col = 1;
    for (const char *q = ps->s; q < ps->p && q < ps->end; q++)
        if (*q == '\n')
            line++, col = 1;
        else
            col++;
    char msg[256];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    snprintf(ps->err, ps->errlen, "line %d col %d: %s", line, col, msg);
}

static void skip_ws(parser *ps)
{
    while (ps->p < ps->end && (*ps->p == ' ' || *ps->p == '\t' || *ps->p == '\n' || *ps->p == '\r'))
        ps->p++;
}

static int lit(parser *ps, const char *word)
{
    size_t n = strlen(word);
    if ((size_t)(ps->end - ps->p) >= n && memcmp(ps->p, word, n) == 0) {
        ps->p += n;
        return 1;
    }
    return 0;
}

static int hex4(parser *ps, unsigned *out)
{
    if (ps->end - ps->p < 4)
        return -1;
    unsigned v = 0;
    for (int i = 0; i < 4; i++) {
        char c = ps->p[i];
        v <<= 4;
        if (c >= '0' && c <= '9')
            v |= (unsigned)(c - '0');
        else if (c >= 'a' && c <= 'f')
            v |= (unsigned)(c - 'a' + 10);
        else if (c >= 'A' && c <= 'F')
            v |= (unsigned)(c - 'A' + 10);
        else
            return -1;
    }
    ps->p += 4;
    *out = v;
    return 0;
}

/* Parses a string at ps->p (which is at the opening quote). */
static char *parse_string(parser *ps, size_t *lenp)
{
    ps->p++;
    size_t cap = 16, n = 0;
    char *b = malloc(cap);
    while (b) {
        if (ps->p >= ps->end) {
            fail(ps, "unterminated string");
            break;
        }
        unsigned char c = (unsigned char)*ps->p++;
        if (c == '"') {
            b[n] = 0;
            if (lenp)
                *lenp = n;
            return b;
        }
        if (c < 0x20) {
            fail(ps, "control character in a string");
            break;
        }
        unsigned cp = c;
        int raw = 1;
        if (c == '\\') {
            raw = 0;
            if (ps->p >= ps->end) {
                fail(ps, "unterminated escape");
                break;
            }
            char e = *ps->p++;
            switch (e) {
            case '"': cp = '"'; break;
            case '\\': cp = '\\'; break;
            case '/': cp = '/'; break;
            case 'b': cp = '\b'; break;
            case 'f': cp = '\f'; break;
            case 'n': cp = '\n'; break;
            case 'r': cp = '\r'; break;
            case 't': cp = '\t'; break;
            case 'u': {
                unsigned lo;
                if (hex4(ps, &cp)) {
                    fail(ps, "bad \\u escape");
                    goto out;
                }
                if (cp >= 0xD800 && cp < 0xDC00 && ps->end - ps->p >= 6 && ps->p[0] == '\\' && ps->p[1] == 'u') {
                    ps->p += 2;
                    if (hex4(ps, &lo) || lo < 0xDC00 || lo >= 0xE000) {
                        fail(ps, "bad surrogate pair");
                        goto out;
                    }
                    cp = 0x10000 + ((cp - 0xD800) << 10) + (lo - 0xDC00);
                }
                break;
            }
            default:
                fail(ps, "unknown escape \\%c", e);
                goto out;
            }
        }
        if (n + 5 >= cap) {
            char *nb = realloc(b, cap * 2);
            if (!nb)
                break;
            b = nb, cap *= 2;
        }
        if (raw || cp < 0x80)
            b[n++] = (char)cp;
        else if (cp < 0x800)
            b[n++] = (char)(0xC0 | cp >> 6), b[n++] = (char)(0x80 | (cp & 0x3F));
        else if (cp < 0x10000)
            b[n++] = (char)(0xE0 | cp >> 12), b[n++] = (char)(0x80 | ((cp >> 6) & 0x3F)),
            b[n++] = (char)(0x80 | (cp & 0x3F));
        else
            b[n++] = (char)(0xF0 | cp >> 18), b[n++] = (char)(0x80 | ((cp >> 12) & 0x3F)),
            b[n++] = (char)(0x80 | ((cp >> 6) & 0x3F)), b[n++] = (char)(0x80 | (cp & 0x3F));
    }
out:
    if (!b)
        fail(ps, "out of memory");
    free(b);
    return NULL;
}

static int parse_number(parser *ps, double *out)
{
    const char *q = ps->p;
    if (q < ps->end && *q == '-')
        q++;
    if (lit(ps, "NaN")) {
        *out = NAN;
        return 0;
    }
    if (q < ps->end && *q == 'I') {
        int neg = *ps->p == '-';
        ps->p = q;
        if (!lit(ps, "Infinity"))
            return -1;
        *out = neg ? -INFINITY : INFINITY;
        return 0;
    }
    const char *digits = q;
    while (q < ps->end && *q >= '0' && *q <= '9')
        q++;
    if (q == digits || (*digits == '0' && q - digits > 1))
        return -1;
    if (q < ps->end && *q == '.') {
        const char *f = ++q;
        while (q < ps->end && *q >= '0' && *q <= '9')
            q++;
        if (q == f)
            return -1;
    }
    if (q < ps->end && (*q == 'e' || *q == 'E')) {
        q++;
        if (q < ps->end && (*q == '+' || *q == '-'))
            q++;
        const char *e = q;
        while (q < ps->end && *q >= '0' && *q <= '9')
            q++;
        if (q == e)
            return -1;
    }
    char buf[400];
    size_t n = (size_t)(q - ps->p);
    if (n >= sizeof buf)
        return -1;
    memcpy(buf, ps->p, n);
    buf[n] = 0;
    *out = strtod(buf, NULL);
    ps->p = q;
    return 0;
}

static void free_value(json_value *v);

static int parse_value(parser *ps, json_value *v, int depth)
{
    memset(v, 0, sizeof *v);
    skip_ws(ps);
    if (depth > JSON_MAX_DEPTH) {
        fail(ps, "nesting deeper than %d", JSON_MAX_DEPTH);
        return -1;
    }
    if (ps->p >= ps->end) {
        fail(ps, "unexpected end of input");
        return -1;
    }
    char c = *ps->p;
    if (c == '{' || c == '[') {
        int obj = c == '{';
        char close = obj ? '}' : ']';
        int cap = 0;
        v->type = obj ? JSON_OBJECT : JSON_ARRAY;
        ps->p++;
        skip_ws(ps);
        if (ps->p < ps->end && *ps->p == close) {
            ps->p++;
            return 0;
        }
        for (;;) {
            if (v->n == cap) {
                cap = cap ? cap * 2 : 4;
                json_value *ni = realloc(v->items, (size_t)cap * sizeof *ni);
                if (ni)
                    v->items = ni;
                char **nk = obj && ni ? realloc(v->keys, (size_t)cap * sizeof *nk) : NULL;
                if (nk)
                    v->keys = nk;
                if (!ni || (obj && !nk)) {
                    fail(ps, "out of memory");
                    return -1;
                }
            }
            if (obj) {
                skip_ws(ps);
                if (ps->p >= ps->end || *ps->p != '"') {
                    fail(ps, "expected a member name");
                    return -1;
                }
                char *k = parse_string(ps, NULL);
                if (!k)
                    return -1;
                v->keys[v->n] = k;
                skip_ws(ps);
                if (ps->p >= ps->end || *ps->p != ':') {
                    free(k);
                    fail(ps, "expected ':'");
                    return -1;
                }
                ps->p++;
            }
            int rc = parse_value(ps, &v->items[v->n], depth + 1);
            v->n++; /* counted even on failure, so free_value releases it */
            if (rc)
                return -1;
            skip_ws(ps);
            if (ps->p < ps->end && *ps->p == ',') {
                ps->p++;
                continue;
            }
            if (ps->p < ps->end && *ps->p == close) {
                ps->p++;
                return 0;
            }
            fail(ps, "expected ',' or '%c'", close);
            return -1;
        }
    }
    if (c == '"') {
        v->type = JSON_STRING;
        v->str = parse_string(ps, &v->len);
        return v->str ? 0 : -1;
    }
    if (lit(ps, "true")) {
        v->type = JSON_TRUE;
        return 0;
    }
    if (lit(ps, "false")) {
        v->type = JSON_FALSE;
        return 0;
    }
    if (lit(ps, "null")) {
        v->type = JSON_NULL;
        return 0;
    }
    v->type = JSON_NUMBER;
    if (parse_number(ps, &v->num)) {
        fail(ps, "unexpected character '%c'", c);
        return -1;
    }
    return 0;
}

static void free_value(json_value *v)
{
    if (v->type == JSON_ARRAY || v->type == JSON_OBJECT) {
        for (int i = 0; i < v->n; i++) {
            free_value(&v->items[i]);
            if (v->keys)
                free(v->keys[i]);
        }
        free(v->items);
        free(v->keys);
    }
    free(v->str);
}

json_value *json_parse(const char *text, size_t len, char *err, size_t errlen)
{
    parser ps = {text, text, text + (text ? len : 0), err, errlen, 0};
    json_value *v = malloc(sizeof *v);
    if (!v) {
        fail(&ps, "out of memory");
        return NULL;
    }
    if (parse_value(&ps, v, 0) == 0) {
        skip_ws(&ps);
        if (ps.p == ps.end)
            return v;
        fail(&ps, "trailing characters after the value");
    }
    free_value(v);
    free(v);
    return NULL;
}

json_value *json_parse_file(const char *path, char *err, size_t errlen)
{
    FILE *f = fopen(path, "rb");
    if (!f) {
        if (err && errlen)
            snprintf(err, errlen, "%s: cannot open", path);
        return NULL;
    }
    size_t cap = 1 << 16, n = 0;
    char *buf = malloc(cap);
    while (buf) {
        size_t got = fread(buf + n, 1, cap - n, f);
        n += got;
        if (got == 0)
            break;
        if (n == cap) {
            char *nb = realloc(buf, cap * 2);
            if (!nb)
                free(buf);
            buf = nb, cap *= 2;
        }
    }
    fclose(f);
    if (!buf) {
        if (err && errlen)
            snprintf(err, errlen, "%s: out of memory", path);
        return NULL;
    }
    json_value *v = json_parse(buf, n, err, errlen);
    free(buf);
    return v;
}

void json_free(json_value *v)
{
    if (v) {
        free_value(v);
        free(v);
    }
}

const json_value *json_get(const json_value *obj, const char *key)
{
    if (!obj || obj->type != JSON_OBJECT || !key)
        return NULL;
    for (int i = obj->n - 1; i >= 0; i--)
        if (strcmp(obj->keys[i], key) == 0)
            return &obj->items[i];
    return NULL;
}

const json_value *json_at(const json_value *arr, int i)
{
    return arr && arr->type == JSON_ARRAY && i >= 0 && i < arr->n ? &arr->items[i] : NULL;
}

int json_len(const json_value *v)
{
    return v && (v->type == JSON_ARRAY || v->type == JSON_OBJECT) ? v->n : 0;
}

double json_num(const json_value *v, double def) { return v && v->type == JSON_NUMBER ? v->num : def; }

const char *json_str(const json_value *v) { return v && v->type == JSON_STRING ? v->str : NULL; }

int json_bool(const json_value *v, int def)
{
    return v && v->type == JSON_TRUE ? 1 : v && v->type == JSON_FALSE ? 0 : def;
}
