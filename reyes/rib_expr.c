/* rib_expr.c: the expressions of IfBegin and ElseIf.
 * SPDX-License-Identifier: Apache-2.0
 *
 * A small recursive-descent evaluator for the PRMan conditional language,
 * enough for what exporters write:
 *   expr  := or
 *   or    := and ('||' and)*          and := cmp ('&&' cmp)*
 *   cmp   := sum (('=='|'!='|'<'|'<='|'>'|'>='|'=~') sum)?
 *   sum   := prod (('+'|'-') prod)*   prod := unary (('*'|'/') unary)*
 *   unary := ('!'|'-') unary | primary
 *   primary := number | 'string' | "string" | $var | ${var}
 *            | defined(var) | '(' expr ')' | bareword (a string)
 * Variables: $Frame, $user:NAME (Attribute "user", then Option "user"),
 * also spelt $Attribute:user:NAME or $Option:user:NAME.  Anything else is
 * undefined: it reads as an empty string with one warning.  Values are
 * numbers or strings; two numbers compare as numbers, anything else as
 * text; =~ is a POSIX extended regular expression match.  Nesting is
 * limited so hostile input cannot exhaust the stack. */
#include <ctype.h>
#include <regex.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "rib_int.h"

#define MAX_DEPTH 64

typedef struct val {
    int is_str;
    double num;
    char str[256];
} val;

typedef struct ex {
    const char *s;
    const ryi_ri *ri;
    ry_log *log;
    const ryi_loc *loc;
    int depth;
    char *why;
    size_t nwhy;
    int failed;
} ex;

static int fail(ex *e, const char *msg)
{
    if (!e->failed)
        snprintf(e->why, e->nwhy, "%s at \"%.30s\"", msg, e->s);
    e->failed = 1;
    return -1;
}

static void ws(ex *e)
{
    while (*e->s == ' ' || *e->s == '\t' || *e->s == '\n' || *e->s == '\r')
        e->s++;
}

static int eat(ex *e, const char *op)
{
    ws(e);
    size_t n = strlen(op);
    if (strncmp(e->s, op, n) != 0)
        return 0;
    e->s += n;
    return 1;
}

static val num_val(double d)
{
    val v;
    memset(&v, 0, sizeof v);
    v.num = d;
    return v;
}

static val str_val(const char *s, size_t n)
{
    val v;
    memset(&v, 0, sizeof v);
    v.is_str = 1;
    if (n >= sizeof v.str)
        n = sizeof v.str - 1;
    memcpy(v.str, s, n);
    v.str[n] = 0;
    return v;
}

static const char *as_text(const val *v, char *buf, size_t n)
{
    if (v->is_str)
        return v->str;
    snprintf(buf, n, "%g", v->num);
    return buf;
}

static int truth(const val *v) { return v->is_str ? v->str[0] != 0 : v->num != 0; }

static int is_varchar(char c) { return isalnum((unsigned char)c) || c == '_' || c == ':' || c == '.'; }

/* Looks a variable up; 1 if defined. */
static int lookup(ex *e, const char *name, val *out)
{
    if (strcmp(name, "Frame") == 0) {
        *out = num_val(ryi_ri_frame(e->ri));
        return 1;
    }
    const char *user = NULL;
    if (strncmp(name, "user:", 5) == 0)
        user = name + 5;
    else if (strncmp(name, "Attribute:user:", 15) == 0)
        user = name + 15;
    else if (strncmp(name, "Option:user:", 12) == 0)
        user = name + 12;
    if (user) {
        const ry_param *p = ryi_ri_user(e->ri, user);
        if (p && p->count > 0) {
            if (p->s)
                *out = str_val(p->s[0], strlen(p->s[0]));
            else if (p->i)
                *out = num_val(p->i[0]);
            else
                *out = num_val(p->f[0]);
            return 1;
        }
    }
    *out = str_val("", 0);
    return 0;
}

static int read_var(ex *e, char *name, size_t n)
{
    int brace = *e->s == '{';
    if (brace)
        e->s++;
    size_t k = 0;
    while (is_varchar(*e->s) && k + 1 < n)
        name[k++] = *e->s++;
    name[k] = 0;
    if (brace && *e->s++ != '}')
        return fail(e, "expected '}'");
    if (k == 0)
        return fail(e, "expected a variable name");
    return 0;
}

static int expr_or(ex *e, val *out);

static int primary(ex *e, val *out)
{
    ws(e);
    char c = *e->s;
    if (c == '(') {
        e->s++;
        if (expr_or(e, out))
            return -1;
        if (!eat(e, ")"))
            return fail(e, "expected ')'");
        return 0;
    }
    if (c == '\'' || c == '"') {
        const char *start = ++e->s;
        while (*e->s && *e->s != c)
            e->s++;
        if (!*e->s)
            return fail(e, "unterminated string");
        *out = str_val(start, (size_t)(e->s - start));
        e->s++;
        return 0;
    }
    if (c == '$') {
        e->s++;
        char name[128];
        if (read_var(e, name, sizeof name))
            return -1;
        if (!lookup(e, name, out)) {
            char key[160];
            snprintf(key, sizeof key, "rib:expr-var:%s", name);
            ry_log_warn_once(e->log, key, e->loc->file, e->loc->line, 0,
                             "IfBegin: variable $%s is not defined; it reads as \"\"", name);
        }
        return 0;
    }
    if (isdigit((unsigned char)c) || c == '.') {
        char *end;
        double d = strtod(e->s, &end);
        if (end == e->s)
            return fail(e, "expected a number");
        e->s = end;
        *out = num_val(d);
        return 0;
    }
    if (isalpha((unsigned char)c) || c == '_') {
        const char *start = e->s;
        while (is_varchar(*e->s))
            e->s++;
        size_t n = (size_t)(e->s - start);
        if (n == 7 && strncmp(start, "defined", 7) == 0 && eat(e, "(")) {
            ws(e);
            if (*e->s == '$')
                e->s++;
            char name[128];
            if (read_var(e, name, sizeof name))
                return -1;
            if (!eat(e, ")"))
                return fail(e, "expected ')'");
            val dummy;
            *out = num_val(lookup(e, name, &dummy));
            return 0;
        }
        if ((n == 4 && strncmp(start, "true", 4) == 0) || (n == 5 && strncmp(start, "false", 5) == 0)) {
            *out = num_val(n == 4);
            return 0;
        }
        *out = str_val(start, n);
        return 0;
    }
    return fail(e, "expected a value");
}

static int unary(ex *e, val *out)
{
    if (++e->depth > MAX_DEPTH)
        return fail(e, "expression nested too deeply");
    int rc;
    if (eat(e, "!")) {
        if (*e->s == '=') /* "!=" belongs to cmp; not reached from here */
            return fail(e, "expected a value");
        rc = unary(e, out);
        if (!rc)
            *out = num_val(!truth(out));
    } else if (eat(e, "-")) {
        rc = unary(e, out);
        if (!rc) {
            if (out->is_str)
                return fail(e, "cannot negate a string");
            out->num = -out->num;
        }
    } else {
        rc = primary(e, out);
    }
    e->depth--;
    return rc;
}

static int arith(ex *e, val *out, int (*sub)(ex *, val *), const char *ops)
{
    if (sub(e, out))
        return -1;
    for (;;) {
        ws(e);
        char c = *e->s;
        if (!c || !strchr(ops, c))
            return 0;
        e->s++;
        val r;
        if (sub(e, &r))
            return -1;
        if (out->is_str || r.is_str)
            return fail(e, "arithmetic on a string");
        switch (c) {
        case '+': out->num += r.num; break;
        case '-': out->num -= r.num; break;
        case '*': out->num *= r.num; break;
        default:
            if (r.num == 0)
                return fail(e, "division by zero");
            out->num /= r.num;
        }
    }
}

static int prod(ex *e, val *out) { return arith(e, out, unary, "*/"); }
static int sum(ex *e, val *out) { return arith(e, out, prod, "+-"); }

/* How much a POSIX ERE expands when compiled, roughly: every token counts
 * at least 1 (glibc builds a node for an empty group, an anchor or an
 * operator too), a group what it holds, and a {m,n} after an atom
 * multiplies it by the larger bound (never by less than 1: a {0} is
 * unrolled all the same).  The compiler unrolls counted repetition, so
 * "((a{255}){255}){255}" is 16 million copies, gigabytes and minutes
 * inside regcomp, where no limit reaches, and "((){255}){255}" crashes it. */
static double regex_size(const char *p)
{
    double stack[32], sum = 0, last = 0;
    int depth = 0;
    while (*p) {
        char c = *p++;
        if (c == '\\' && *p) {
            p++;
            sum += last = 1;
        } else if (c == '[') {
            if (*p == '^')
                p++;
            if (*p == ']')
                p++;
            while (*p && *p != ']')
                p++;
            if (*p)
                p++;
            sum += last = 1;
        } else if (c == '(') {
            if (depth == 32)
                return 1e300;
            stack[depth++] = sum;
            sum = last = 0;
        } else if (c == ')' && depth > 0) {
            last = sum + 1;
            sum = stack[--depth] + last;
        } else if (c == '{') {
            long lo = strtol(p, (char **)&p, 10), hi = lo;
            if (*p == ',')
                hi = p[1] == '}' ? lo + 1 : strtol(p + 1, (char **)&p, 10);
            while (*p && *p != '}')
                p++;
            if (*p)
                p++;
            double times = (double)(hi > lo ? hi : lo);
            if (times < 1)
                times = 1;
            sum += last * (times - 1) + 1;
            last *= times;
        } else {
            sum += 1; /* an operator or anchor: a node, and it may repeat what it follows */
            if (c != '*' && c != '+' && c != '?')
                last = 1;
            else
                last += 1;
        }
    }
    while (depth > 0)
        sum += stack[--depth];
    return sum;
}

static int cmp(ex *e, val *out)
{
    if (sum(e, out))
        return -1;
    static const char *ops[] = {"==", "!=", "<=", ">=", "=~", "<", ">"};
    int op = -1;
    for (int k = 0; k < 7 && op < 0; k++)
        if (eat(e, ops[k]))
            op = k;
    if (op < 0)
        return 0;
    val r;
    if (sum(e, &r))
        return -1;
    int res;
    if (op == 4) {
        char ba[64], bb[64];
        regex_t re;
        const char *pat = as_text(&r, bb, sizeof bb);
        if (regex_size(pat) > 500)
            return fail(e, "regular expression too large once its counted repetitions are "
                           "unrolled (at most 500 pieces)");
        if (regcomp(&re, pat, REG_EXTENDED | REG_NOSUB) != 0)
            return fail(e, "bad regular expression");
        res = regexec(&re, as_text(out, ba, sizeof ba), 0, NULL, 0) == 0;
        regfree(&re);
    } else {
        int c;
        if (!out->is_str && !r.is_str) {
            c = out->num < r.num ? -1 : out->num > r.num;
        } else {
            char ba[64], bb[64];
            c = strcmp(as_text(out, ba, sizeof ba), as_text(&r, bb, sizeof bb));
        }
        switch (op) {
        case 0: res = c == 0; break;
        case 1: res = c != 0; break;
        case 2: res = c <= 0; break;
        case 3: res = c >= 0; break;
        case 5: res = c < 0; break;
        default: res = c > 0;
        }
    }
    *out = num_val(res);
    return 0;
}

static int expr_and(ex *e, val *out)
{
    if (cmp(e, out))
        return -1;
    while (eat(e, "&&")) {
        val r;
        if (cmp(e, &r))
            return -1;
        *out = num_val(truth(out) && truth(&r));
    }
    return 0;
}

static int expr_or(ex *e, val *out)
{
    if (++e->depth > MAX_DEPTH)
        return fail(e, "expression nested too deeply");
    if (expr_and(e, out))
        return -1;
    while (eat(e, "||")) {
        val r;
        if (expr_and(e, &r))
            return -1;
        *out = num_val(truth(out) || truth(&r));
    }
    e->depth--;
    return 0;
}

int ryi_expr_eval(const char *expr, const ryi_ri *ri, ry_log *log, const ryi_loc *loc,
                  int *result, char *why, size_t nwhy)
{
    ex e = {expr, ri, log, loc, 0, why, nwhy, 0};
    val v;
    if (expr_or(&e, &v))
        return -1;
    ws(&e);
    if (*e.s)
        return fail(&e, "expected an operator or the end");
    *result = truth(&v);
    return 0;
}
