/* rib_param.c: decoding a request's arguments, and parameter list types.
 * SPDX-License-Identifier: Apache-2.0
 *
 * Positional arguments are taken left to right from q->pos.  The rest of a
 * request is a parameter list of "name" value pairs; a name's type comes,
 * in this order, from an inline declaration ("uniform float width"), a
 * Declare, or the standard table below.  An undeclared name is kept with a
 * type guessed from its values (float or string) and a warning, because
 * real RIB files carry many renderer-specific names that nothing here reads;
 * a value of the wrong kind for a declared type is an error naming the
 * parameter. */
#include <float.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "rib_int.h"

/* The RenderMan standard declarations (RISpec 3.2 and the standard
 * shaders), plus the option, attribute and display names this reader
 * understands, and "mapname", which Ptex-era shaders use. */
static const struct {
    const char *name, *decl;
} std_decls[] = {
    {"P", "vertex point"}, {"Pz", "vertex float"}, {"Pw", "vertex hpoint"},
    {"N", "varying normal"}, {"Np", "uniform normal"}, {"Cs", "varying color"},
    {"Os", "varying color"}, {"s", "varying float"}, {"t", "varying float"},
    {"st", "varying float[2]"}, {"width", "varying float"}, {"constantwidth", "constant float"},
    {"fov", "float"}, {"intensity", "float"}, {"lightcolor", "color"}, {"from", "point"},
    {"to", "point"}, {"coneangle", "float"}, {"conedeltaangle", "float"},
    {"beamdistribution", "float"}, {"Ka", "float"}, {"Kd", "float"}, {"Ks", "float"},
    {"Kr", "float"}, {"Km", "float"}, {"roughness", "float"}, {"specularcolor", "color"},
    {"texturename", "string"}, {"shadowname", "string"}, {"mapname", "string"},
    {"distance", "float"}, {"mindistance", "float"}, {"maxdistance", "float"},
    {"background", "color"}, {"amplitude", "float"},
    /* Attribute */
    {"sphere", "float"}, {"coordinatesystem", "string"}, {"name", "string"},
    /* Option */
    {"bucketsize", "integer[2]"}, {"gridsize", "integer"}, {"eyesplits", "integer"},
    {"texturememory", "integer"}, {"othreshold", "color"}, {"zthreshold", "color"},
    {"shader", "string"}, {"texture", "string"}, {"archive", "string"},
    {"procedural", "string"}, {"display", "string"}, {"resource", "string"},
    /* Hider, Display */
    {"jitter", "integer"}, {"depthfilter", "string"}, {"quantize", "float[4]"},
    {"dither", "float"}, {"compression", "string"}, {"origin", "integer[2]"},
    {"resolution", "integer[2]"},
};

int ryi_std_decl(const char *name, ry_pdecl *out)
{
    for (size_t k = 0; k < sizeof std_decls / sizeof *std_decls; k++)
        if (strcmp(std_decls[k].name, name) == 0)
            return ry_pdecl_parse(std_decls[k].decl, out) == 0;
    return 0;
}

int ryi_to_int(double v, int *out)
{
    if (!(v >= -2147483648.0 && v <= 2147483647.0) || v != (double)(long long)v)
        return -1;
    *out = (int)v;
    return 0;
}

static int to_float(double v, float *out)
{
    if (!(v >= -FLT_MAX && v <= FLT_MAX))
        return -1;
    *out = (float)v;
    return 0;
}

static const char *describe(const ryi_arg *a, char *buf, size_t n)
{
    if (!a)
        snprintf(buf, n, "end of request");
    else if (a->is_array && a->n == 0)
        snprintf(buf, n, "an empty array");
    else if (a->is_array)
        snprintf(buf, n, "an array of %d %s", a->n,
                 a->kind == RYI_ARG_NUM ? (a->n == 1 ? "number" : "numbers")
                                        : (a->n == 1 ? "string" : "strings"));
    else if (a->kind == RYI_ARG_NUM)
        snprintf(buf, n, "number %g", a->num[0]);
    else
        snprintf(buf, n, "string \"%.60s\"", a->str[0]);
    return buf;
}

int ryi_req_fail(ryi_req *q, const ryi_arg *a, int code, const char *fmt, ...)
{
    char msg[400];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    int line = a ? a->line : q->loc.line, col = a ? a->col : q->loc.col;
    return ry_errf(q->err, code, "%s:%d:%d: %s: %s", q->loc.file, line, col, q->name, msg);
}

void ryi_req_warn_once(ryi_req *q, const char *detail, const char *fmt, ...)
{
    char key[256], msg[400];
    snprintf(key, sizeof key, "rib:%s:%s", q->name, detail);
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    ry_log_warn_once(q->log, key, q->loc.file, q->loc.line, 0, "%s", msg);
}

int ryi_req_more(const ryi_req *q) { return q->pos < q->nargs; }
const ryi_arg *ryi_req_peek(const ryi_req *q) { return q->pos < q->nargs ? &q->args[q->pos] : NULL; }

static int expected(ryi_req *q, const char *what, const char *kind)
{
    char d[96];
    const ryi_arg *a = ryi_req_peek(q);
    return ryi_req_fail(q, a, RY_EPARSE, "expected %s (%s), got %s", kind, what,
                        describe(a, d, sizeof d));
}

int ryi_req_float(ryi_req *q, const char *what, float *out) { return ryi_req_floats(q, what, 1, out); }

int ryi_req_int(ryi_req *q, const char *what, int *out)
{
    const ryi_arg *a = ryi_req_peek(q);
    if (!a || a->kind != RYI_ARG_NUM || a->n != 1)
        return expected(q, what, "an integer");
    if (ryi_to_int(a->num[0], out) != 0)
        return ryi_req_fail(q, a, RY_EPARSE, "expected an integer (%s), got %g", what, a->num[0]);
    q->pos++;
    return RY_OK;
}

int ryi_req_floats(ryi_req *q, const char *what, int n, float *out)
{
    const ryi_arg *a = ryi_req_peek(q);
    if (a && a->kind == RYI_ARG_NUM && a->is_array) {
        if (a->n != n) {
            char kind[48];
            snprintf(kind, sizeof kind, "%d number%s", n, n == 1 ? "" : "s");
            return expected(q, what, kind);
        }
        for (int k = 0; k < n; k++)
            if (to_float(a->num[k], &out[k]) != 0)
                return ryi_req_fail(q, a, RY_EPARSE, "%s: %g is out of range", what, a->num[k]);
        q->pos++;
        return RY_OK;
    }
    for (int k = 0; k < n; k++) {
        a = ryi_req_peek(q);
        if (!a || a->kind != RYI_ARG_NUM || a->is_array) {
            char kind[48];
            snprintf(kind, sizeof kind, "%d number%s", n, n == 1 ? "" : "s");
            return expected(q, what, kind);
        }
        if (to_float(a->num[0], &out[k]) != 0)
            return ryi_req_fail(q, a, RY_EPARSE, "%s: %g is out of range", what, a->num[0]);
        q->pos++;
    }
    return RY_OK;
}

int ryi_req_string(ryi_req *q, const char *what, const char **out)
{
    const ryi_arg *a = ryi_req_peek(q);
    /* A one-string array is accepted too: some exporters bracket them. */
    if (!a || a->kind != RYI_ARG_STR || a->n != 1)
        return expected(q, what, "a string");
    *out = a->str[0];
    q->pos++;
    return RY_OK;
}

int ryi_req_num_array(ryi_req *q, const char *what, const double **v, int *n)
{
    const ryi_arg *a = ryi_req_peek(q);
    if (!a || a->kind != RYI_ARG_NUM)
        return expected(q, what, "an array of numbers");
    *v = a->num;
    *n = a->n;
    q->pos++;
    return RY_OK;
}

int ryi_req_str_array(ryi_req *q, const char *what, const char *const **v, int *n)
{
    const ryi_arg *a = ryi_req_peek(q);
    if (!a || (a->kind != RYI_ARG_STR && !(a->is_array && a->n == 0)))
        return expected(q, what, "an array of strings");
    *v = a->str;
    *n = a->n;
    q->pos++;
    return RY_OK;
}

int ryi_req_int_array(ryi_req *q, const char *what, int **out, int *n)
{
    const ryi_arg *a = ryi_req_peek(q);
    const double *v;
    int rc = ryi_req_num_array(q, what, &v, n);
    if (rc)
        return rc;
    *out = NULL;
    if (*n == 0)
        return RY_OK;
    int *r = malloc((size_t)*n * sizeof *r);
    if (!r)
        return ryi_req_fail(q, a, RY_ENOMEM, "out of memory");
    for (int k = 0; k < *n; k++)
        if (ryi_to_int(v[k], &r[k]) != 0) {
            free(r);
            return ryi_req_fail(q, a, RY_EPARSE, "%s: expected integers, got %g (value %d)", what,
                                v[k], k + 1);
        }
    *out = r;
    return RY_OK;
}

int ryi_req_done(ryi_req *q)
{
    if (q->pos >= q->nargs)
        return RY_OK;
    char d[96];
    return ryi_req_fail(q, &q->args[q->pos], RY_EPARSE, "expected no more arguments, got %s",
                        describe(&q->args[q->pos], d, sizeof d));
}

/* ------------------------------------------------------ parameter lists */

static int is_space(char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\r'; }

/* Splits "[class] type name" into a declaration and the bare name (into
 * name[]), or looks the bare name up.  Returns 1 if typed, 0 if undeclared,
 * or an error. */
static int resolve(ryi_req *q, const ryi_arg *na, const char *tok, char *name, size_t nname,
                   ry_pdecl *d)
{
    size_t len = strlen(tok);
    while (len > 0 && is_space(tok[len - 1]))
        len--;
    size_t start = len;
    while (start > 0 && !is_space(tok[start - 1]))
        start--;
    size_t lead = 0;
    while (lead < start && is_space(tok[lead]))
        lead++;
    if (len - start == 0 || len - lead >= nname)
        return ryi_req_fail(q, na, RY_EPARSE, "bad parameter name \"%.60s\"", tok);
    size_t pre = start;
    while (pre > lead && is_space(tok[pre - 1]))
        pre--;
    if (pre > lead) {
        char dbuf[128];
        if (pre - lead < sizeof dbuf) {
            memcpy(dbuf, tok + lead, pre - lead);
            dbuf[pre - lead] = 0;
            if (ry_pdecl_parse(dbuf, d) == 0) {
                memcpy(name, tok + start, len - start);
                name[len - start] = 0;
                return 1;
            }
        }
        /* Not a declaration: a name with a space in it, which some
         * renderers' options have ("enable lerp"). */
    }
    memcpy(name, tok + lead, len - lead);
    name[len - lead] = 0;
    if (ryi_ri_find_decl(q->ri, name, d) || ryi_std_decl(name, d))
        return 1;
    return 0;
}

static int quiet_undeclared(const ryi_req *q)
{
    /* Option, Attribute and friends warn about the whole unknown name.  A
     * shader's parameters are declared by the shader, as RenderMan reads
     * them from the compiled shader: binding it checks the name and the
     * number of values (ry_shader_bind; the requests this renderer does
     * not bind are said to be ignored as a whole). */
    static const char *const quiet[] = {"Option", "Attribute", "Hider", "Display", "Resource",
                                        "Surface", "Displacement", "LightSource",
                                        "AreaLightSource", "Atmosphere", "Interior", "Exterior",
                                        "Imager", "Deformation"};
    for (size_t k = 0; k < sizeof quiet / sizeof *quiet; k++)
        if (strcmp(q->name, quiet[k]) == 0)
            return 1;
    return 0;
}

static int convert(ryi_req *q, const ryi_arg *va, ry_param *p)
{
    const char *tn = ry_ptype_name(p->decl.type);
    int n = va->n;
    int elem = ry_ptype_size(p->decl.type) * p->decl.arraylen;
    if (p->decl.type == RY_PT_STRING) {
        if (va->kind != RYI_ARG_STR && n > 0)
            return ryi_req_fail(q, va, RY_EPARSE, "parameter \"%s\" is declared %s, got numbers",
                                p->name, tn);
    } else if (va->kind != RYI_ARG_NUM) {
        return ryi_req_fail(q, va, RY_EPARSE, "parameter \"%s\" is declared %s, got strings",
                            p->name, tn);
    }
    if (n % elem != 0)
        return ryi_req_fail(q, va, RY_EPARSE,
                            "parameter \"%s\" (%s%s) needs a multiple of %d values, got %d",
                            p->name, tn, p->decl.arraylen > 1 ? "[]" : "", elem, n);
    p->count = n;
    size_t sz = n > 0 ? (size_t)n : 1;
    switch (p->decl.type) {
    case RY_PT_STRING:
        if (!(p->s = calloc(sz, sizeof *p->s)))
            return ryi_req_fail(q, va, RY_ENOMEM, "out of memory");
        for (int k = 0; k < n; k++)
            if (!(p->s[k] = strdup(va->str[k]))) {
                p->count = k;
                return ryi_req_fail(q, va, RY_ENOMEM, "out of memory");
            }
        break;
    case RY_PT_INT:
        if (!(p->i = malloc(sz * sizeof *p->i)))
            return ryi_req_fail(q, va, RY_ENOMEM, "out of memory");
        for (int k = 0; k < n; k++)
            if (ryi_to_int(va->num[k], &p->i[k]) != 0)
                return ryi_req_fail(q, va, RY_EPARSE,
                                    "parameter \"%s\" is declared integer, got %g", p->name,
                                    va->num[k]);
        break;
    default:
        if (!(p->f = malloc(sz * sizeof *p->f)))
            return ryi_req_fail(q, va, RY_ENOMEM, "out of memory");
        for (int k = 0; k < n; k++)
            if (to_float(va->num[k], &p->f[k]) != 0)
                return ryi_req_fail(q, va, RY_EPARSE, "parameter \"%s\": %g is out of range",
                                    p->name, va->num[k]);
    }
    return RY_OK;
}

static int append(ry_paramlist *pl, ry_param *p)
{
    ry_param *np = realloc(pl->p, (size_t)(pl->n + 1) * sizeof *np);
    if (!np)
        return -1;
    pl->p = np;
    pl->p[pl->n++] = *p;
    memset(p, 0, sizeof *p);
    return 0;
}

int ryi_req_params(ryi_req *q, ry_paramlist *out)
{
    while (q->pos < q->nargs) {
        const ryi_arg *na = &q->args[q->pos];
        if (na->kind != RYI_ARG_STR || na->is_array) {
            char d[96];
            return ryi_req_fail(q, na, RY_EPARSE, "expected a parameter name, got %s",
                                describe(na, d, sizeof d));
        }
        if (q->pos + 1 >= q->nargs)
            return ryi_req_fail(q, na, RY_EPARSE, "expected a value for parameter \"%.60s\", got end of request",
                                na->str[0]);
        const ryi_arg *va = &q->args[q->pos + 1];
        q->pos += 2;
        char name[128];
        ry_pdecl d;
        int typed = resolve(q, na, na->str[0], name, sizeof name, &d);
        if (typed < 0)
            return typed;
        if (!typed) {
            d.type = va->kind == RYI_ARG_STR ? RY_PT_STRING : RY_PT_FLOAT;
            d.klass = RY_PC_UNIFORM;
            d.arraylen = 1;
            if (!quiet_undeclared(q)) {
                char detail[160];
                snprintf(detail, sizeof detail, "undeclared:%s", name);
                ryi_req_warn_once(q, detail, "%s: parameter \"%s\" is not declared; taken as %s",
                                  q->name, name, ry_ptype_name(d.type));
            }
        }
        if (va->n == 0) {
            char detail[160];
            snprintf(detail, sizeof detail, "empty:%s", name);
            ryi_req_warn_once(q, detail, "%s: parameter \"%s\" has no values and is ignored",
                              q->name, name);
            continue;
        }
        ry_param p;
        memset(&p, 0, sizeof p);
        p.decl = d;
        if (!(p.name = strdup(name)))
            return ryi_req_fail(q, na, RY_ENOMEM, "out of memory");
        int rc = convert(q, va, &p);
        if (rc == RY_OK && append(out, &p) != 0)
            rc = ryi_req_fail(q, na, RY_ENOMEM, "out of memory");
        if (rc) {
            ry_param_free(&p);
            return rc;
        }
    }
    return RY_OK;
}
