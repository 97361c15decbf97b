/* param.c: parameter list storage, declarations and typed getters. */
#include "param.h"

#include <stdlib.h>
#include <string.h>

int ry_ptype_size(ry_ptype t)
{
    switch (t) {
    case RY_PT_COLOR: case RY_PT_POINT: case RY_PT_VECTOR: case RY_PT_NORMAL: return 3;
    case RY_PT_HPOINT: return 4;
    case RY_PT_MATRIX: return 16;
    default: return 1;
    }
}

const char *ry_ptype_name(ry_ptype t)
{
    static const char *names[] = {"float", "integer", "string", "color", "point",
                                  "vector", "normal", "hpoint", "matrix"};
    return (unsigned)t < sizeof names / sizeof *names ? names[t] : "?";
}

const char *ry_pclass_name(ry_pclass c)
{
    static const char *names[] = {"constant", "uniform", "varying", "vertex", "facevarying",
                                  "facevertex"};
    return (unsigned)c < sizeof names / sizeof *names ? names[c] : "?";
}

static const char *skip_ws(const char *s)
{
    while (*s == ' ' || *s == '\t')
        s++;
    return s;
}

/* Matches word w at s followed by a non-identifier character. */
static int word(const char **s, const char *w)
{
    size_t n = strlen(w);
    if (strncmp(*s, w, n) != 0)
        return 0;
    char c = (*s)[n];
    if ((c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_')
        return 0;
    *s += n;
    return 1;
}

int ry_pdecl_parse(const char *text, ry_pdecl *out)
{
    static const struct { const char *w; ry_pclass c; } classes[] = {
        {"constant", RY_PC_CONSTANT}, {"uniform", RY_PC_UNIFORM}, {"varying", RY_PC_VARYING},
        {"vertex", RY_PC_VERTEX}, {"facevarying", RY_PC_FACEVARYING},
        {"facevertex", RY_PC_FACEVERTEX}};
    static const struct { const char *w; ry_ptype t; } types[] = {
        {"float", RY_PT_FLOAT}, {"integer", RY_PT_INT}, {"int", RY_PT_INT},
        {"string", RY_PT_STRING}, {"color", RY_PT_COLOR}, {"point", RY_PT_POINT},
        {"vector", RY_PT_VECTOR}, {"normal", RY_PT_NORMAL}, {"hpoint", RY_PT_HPOINT},
        {"matrix", RY_PT_MATRIX}};
    ry_pdecl d = {RY_PT_FLOAT, RY_PC_UNIFORM, 1};
    const char *s = skip_ws(text);
    for (size_t k = 0; k < sizeof classes / sizeof *classes; k++)
        if (word(&s, classes[k].w)) {
            d.klass = classes[k].c;
            s = skip_ws(s);
            break;
        }
    size_t k;
    for (k = 0; k < sizeof types / sizeof *types; k++)
        if (word(&s, types[k].w))
            break;
    if (k == sizeof types / sizeof *types)
        return -1;
    d.type = types[k].t;
    s = skip_ws(s);
    if (*s == '[') {
        char *end;
        long n = strtol(s + 1, &end, 10);
        if (end == s + 1 || n < 1 || n > 1 << 20)
            return -1;
        s = skip_ws(end);
        if (*s != ']')
            return -1;
        d.arraylen = (int)n;
        s = skip_ws(s + 1);
    }
    if (*s != '\0')
        return -1;
    *out = d;
    return 0;
}

void ry_param_free(ry_param *p)
{
    free(p->name);
    free(p->f);
    free(p->i);
    if (p->s)
        for (int k = 0; k < p->count; k++)
            free(p->s[k]);
    free(p->s);
    memset(p, 0, sizeof *p);
}

static int param_copy(ry_param *dst, const ry_param *src)
{
    memset(dst, 0, sizeof *dst);
    dst->decl = src->decl;
    dst->count = src->count;
    dst->name = strdup(src->name ? src->name : "");
    if (!dst->name)
        return -1;
    size_t n = src->count > 0 ? (size_t)src->count : 0;
    if (src->f) {
        if (!(dst->f = malloc((n ? n : 1) * sizeof *dst->f)))
            goto oom;
        memcpy(dst->f, src->f, n * sizeof *dst->f);
    }
    if (src->i) {
        if (!(dst->i = malloc((n ? n : 1) * sizeof *dst->i)))
            goto oom;
        memcpy(dst->i, src->i, n * sizeof *dst->i);
    }
    if (src->s) {
        if (!(dst->s = calloc(n ? n : 1, sizeof *dst->s)))
            goto oom;
        for (size_t k = 0; k < n; k++)
            if (!(dst->s[k] = strdup(src->s[k] ? src->s[k] : "")))
                goto oom;
    }
    return 0;
oom:
    ry_param_free(dst);
    return -1;
}

int ry_paramlist_add(ry_paramlist *pl, const ry_param *p)
{
    ry_param *np = realloc(pl->p, (size_t)(pl->n + 1) * sizeof *np);
    if (!np)
        return -1;
    pl->p = np;
    if (param_copy(&pl->p[pl->n], p) != 0)
        return -1;
    pl->n++;
    return 0;
}

int ry_paramlist_copy(ry_paramlist *dst, const ry_paramlist *src)
{
    dst->p = NULL;
    dst->n = 0;
    for (int k = 0; k < src->n; k++)
        if (ry_paramlist_add(dst, &src->p[k]) != 0) {
            ry_paramlist_free(dst);
            return -1;
        }
    return 0;
}

void ry_paramlist_free(ry_paramlist *pl)
{
    for (int k = 0; k < pl->n; k++)
        ry_param_free(&pl->p[k]);
    free(pl->p);
    pl->p = NULL;
    pl->n = 0;
}

const ry_param *ry_paramlist_find(const ry_paramlist *pl, const char *name)
{
    if (!pl)
        return NULL;
    /* Last one wins, as when a request repeats a parameter. */
    for (int k = pl->n - 1; k >= 0; k--)
        if (strcmp(pl->p[k].name, name) == 0)
            return &pl->p[k];
    return NULL;
}

float ry_param_float(const ry_paramlist *pl, const char *name, float dflt)
{
    const ry_param *p = ry_paramlist_find(pl, name);
    if (p && p->f && p->count >= 1)
        return p->f[0];
    if (p && p->i && p->count >= 1)
        return (float)p->i[0];
    return dflt;
}

int ry_param_int(const ry_paramlist *pl, const char *name, int dflt)
{
    const ry_param *p = ry_paramlist_find(pl, name);
    if (p && p->i && p->count >= 1)
        return p->i[0];
    if (p && p->f && p->count >= 1)
        return (int)p->f[0];
    return dflt;
}

const char *ry_param_string(const ry_paramlist *pl, const char *name, const char *dflt)
{
    const ry_param *p = ry_paramlist_find(pl, name);
    if (p && p->s && p->count >= 1)
        return p->s[0];
    return dflt;
}

int ry_param_floats(const ry_paramlist *pl, const char *name, int n, float *out)
{
    const ry_param *p = ry_paramlist_find(pl, name);
    if (!p || p->count < n)
        return 0;
    if (p->f) {
        memcpy(out, p->f, (size_t)n * sizeof *out);
        return 1;
    }
    if (p->i) {
        for (int k = 0; k < n; k++)
            out[k] = (float)p->i[k];
        return 1;
    }
    return 0;
}
