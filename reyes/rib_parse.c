/* rib_parse.c: the RIB request loop (the entry points of rib.h).
 * SPDX-License-Identifier: Apache-2.0
 *
 * A RIB file is a sequence of requests: a name followed by arguments up to
 * the next name.  The loop collects one request's arguments into reusable
 * buffers (numbers, string bytes, argument records), turns them into
 * ryi_arg views and calls the request's handler from rib_req.c.  Unknown
 * requests warn once and are skipped.
 *
 * The loop itself handles what changes which requests run:
 *   - IfBegin/ElseIf/Else/IfEnd: a stack of conditions; while a branch is
 *     not taken, requests are read (so syntax errors still show) but not run.
 *   - MotionBegin/MotionEnd: motion blur is not supported, so only the first
 *     request of a motion block runs (its first time sample).
 *   - ArchiveBegin/End: its body is an inline archive for a later
 *     ReadArchive, which is not supported: skipped, with a warning.
 *     (ObjectBegin/End are requests of ri.c, which records and instances
 *     them.)
 *   - ReadArchive: the archive is found (see rib.h for the search order),
 *     checked against the stack of open files for loops and depth, and read
 *     in place by a nested loop over its own lexer.
 *
 * Argument buffers are shared by nested archives: a handler's arguments are
 * only valid until it calls ryi_parse_archive, which copies what it needs. */
#include <ctype.h>
#include <errno.h>
#include <limits.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "rib.h"
#include "rib_int.h"
#include "rib_lex.h"
#include "textfile.h"

#define DEFAULT_MAX_DEPTH 16
/* Archives read in all, counting each read of the same one: archives that
 * each read the next ten times, 15 deep, are no loop and within the depth,
 * but 10^15 reads. */
#define DEFAULT_MAX_ARCHIVE_READS 100000

typedef struct argrec {
    ryi_argkind kind;
    int is_array, n, line, col;
    size_t off; /* into nums, or into stroffs */
} argrec;

typedef struct cond {
    int parent; /* the enclosing code runs */
    int taken;  /* some branch of this IfBegin ran or is running */
    int active; /* the current branch runs */
    ryi_loc loc;
} cond;

typedef struct openfile {
    char *name;  /* as given in messages */
    char *canon; /* realpath, for loop detection */
} openfile;

struct ryi_parser {
    ryi_ri *ri;
    ry_log *log;
    char *cli_archive_path;
    int max_depth;
    long archive_reads, max_archive_reads;
    size_t max_numbers;     /* in one request (MAX_REQUEST_NUMBERS) */
    int forbid_archives;
    int unknown_fails;
    openfile *files;
    int nfiles;
    double *nums;
    size_t nnums, capnums;
    char *chars;
    size_t nchars, capchars;
    size_t *stroffs;
    size_t nstrs, capstrs;
    argrec *recs;
    int nrecs, caprecs;
    ryi_arg *views;
    const char **strptrs;
    int capviews;
    size_t capptrs;
    cond *conds;
    int nconds, capconds;
    int in_motion, motion_ran;
    int skip_depth;         /* inside ArchiveBegin bodies */
    const char *skip_end;   /* the request that ends the outermost one */
    ryi_loc skip_loc;       /* where the outermost one began */
    int eof_line, eof_col;  /* where the last file read ended */
};

static int grow(void **p, size_t *cap, size_t need, size_t elem)
{
    if (need <= *cap)
        return 0;
    size_t nc = *cap ? *cap : 64;
    while (nc < need) {
        if (nc > SIZE_MAX / 2 / elem)
            return -1;
        nc *= 2;
    }
    void *np = realloc(*p, nc * elem);
    if (!np)
        return -1;
    *p = np;
    *cap = nc;
    return 0;
}

static int nomem(const char *file, const ryi_token *t, ry_err *err)
{
    return ry_errf(err, RY_ENOMEM, "%s:%d:%d: out of memory", file, t->line, t->col);
}

/* Numbers one request's arrays may hold: 2^27 (a gigabyte as doubles, ten
 * times a 10-million-point mesh's); the caps on its strings and separate
 * values follow from it (push_str, push_rec).  A small gzip RIB can inflate to gigabytes of
 * digits, which would otherwise be held four times over as doubles. */
#define MAX_REQUEST_NUMBERS ((size_t)1 << 27)

static int push_num(ryi_parser *p, double v)
{
    if (p->nnums >= p->max_numbers)
        return -2;
    if (grow((void **)&p->nums, &p->capnums, p->nnums + 1, sizeof *p->nums))
        return -1;
    p->nums[p->nnums++] = v;
    return 0;
}

/* Strings are held as their bytes plus two words each, and a separate
 * value (a bare number, a string, an array) as a record and a view of
 * some 50 bytes: their caps scale with the numbers' so a request stays
 * within a few gigabytes whatever it holds. */
static int push_str(ryi_parser *p, const char *s, size_t len)
{
    if (p->nstrs >= p->max_numbers / 8 + 64 || p->nchars + len >= 2 * p->max_numbers + 4096)
        return -2;
    if (grow((void **)&p->chars, &p->capchars, p->nchars + len + 1, 1) ||
        grow((void **)&p->stroffs, &p->capstrs, p->nstrs + 1, sizeof *p->stroffs))
        return -1;
    p->stroffs[p->nstrs++] = p->nchars;
    memcpy(p->chars + p->nchars, s, len);
    p->nchars += len;
    p->chars[p->nchars++] = 0;
    return 0;
}

static int push_rec(ryi_parser *p, const argrec *r)
{
    if ((size_t)p->nrecs >= p->max_numbers / 32 + 64)
        return -2;
    size_t cap = (size_t)p->caprecs;
    if (grow((void **)&p->recs, &cap, (size_t)p->nrecs + 1, sizeof *p->recs) || cap > INT_MAX)
        return -1;
    p->caprecs = (int)cap;
    p->recs[p->nrecs++] = *r;
    return 0;
}

/* A push that failed: past a cap (-2), or out of memory. */
static int push_failed(const ryi_parser *p, int pr, const char *file, const ryi_token *t,
                       ry_err *err)
{
    if (pr == -2)
        return ry_errf(err, RY_ENOMEM, "%s:%d:%d: the request is too large: more than %zu "
                       "numbers in its arrays, %zu strings, %zu bytes of strings or %zu separate "
                       "values", file, t->line, t->col, p->max_numbers, p->max_numbers / 8 + 64,
                       2 * p->max_numbers + 4096, p->max_numbers / 32 + 64);
    return nomem(file, t, err);
}

/* Reads arguments until the next request name (left in *tok). */
static int collect(ryi_parser *p, ryi_lex *lx, ryi_token *tok, ry_err *err)
{
    const char *file = ryi_lex_file(lx);
    p->nnums = p->nchars = p->nstrs = 0;
    p->nrecs = 0;
    for (;;) {
        int rc = ryi_lex_next(lx, tok, err);
        if (rc)
            return rc;
        argrec r = {RYI_ARG_NUM, 0, 1, tok->line, tok->col, 0};
        switch (tok->kind) {
        case RYI_TK_EOF:
        case RYI_TK_NAME:
            return RY_OK;
        case RYI_TK_NUMBER:
            r.off = p->nnums;
            if ((rc = push_num(p, tok->num)) || (rc = push_rec(p, &r)))
                return push_failed(p, rc, file, tok, err);
            break;
        case RYI_TK_STRING:
            r.kind = RYI_ARG_STR;
            r.off = p->nstrs;
            if ((rc = push_str(p, tok->text, tok->len)) || (rc = push_rec(p, &r)))
                return push_failed(p, rc, file, tok, err);
            break;
        case RYI_TK_RBRACK:
            return ry_errf(err, RY_EPARSE, "%s:%d:%d: expected a value, got ']' without '['", file,
                           tok->line, tok->col);
        case RYI_TK_LBRACK: {
            r.is_array = 1;
            r.n = 0;
            int kind = -1;
            size_t noff = p->nnums, soff = p->nstrs;
            for (;;) {
                ryi_token t;
                if ((rc = ryi_lex_next(lx, &t, err)))
                    return rc;
                if (t.kind == RYI_TK_RBRACK)
                    break;
                char d[96];
                if (t.kind == RYI_TK_NUMBER && kind != RYI_ARG_STR) {
                    kind = RYI_ARG_NUM;
                    if ((rc = push_num(p, t.num)))
                        return push_failed(p, rc, file, &t, err);
                } else if (t.kind == RYI_TK_STRING && kind != RYI_ARG_NUM) {
                    kind = RYI_ARG_STR;
                    if ((rc = push_str(p, t.text, t.len)))
                        return push_failed(p, rc, file, &t, err);
                } else if (t.kind == RYI_TK_NUMBER || t.kind == RYI_TK_STRING) {
                    return ry_errf(err, RY_EPARSE,
                                   "%s:%d:%d: expected %s in the array opened at %d:%d, got %s",
                                   file, t.line, t.col, kind == RYI_ARG_NUM ? "a number" : "a string",
                                   r.line, r.col, ryi_tk_describe(&t, d, sizeof d));
                } else {
                    return ry_errf(err, RY_EPARSE,
                                   "%s:%d:%d: expected ']' to close the array opened at %d:%d, got %s",
                                   file, t.line, t.col, r.line, r.col,
                                   ryi_tk_describe(&t, d, sizeof d));
                }
                if (r.n == INT_MAX)
                    return nomem(file, &t, err);
                r.n++;
            }
            r.kind = kind == RYI_ARG_STR ? RYI_ARG_STR : RYI_ARG_NUM;
            r.off = r.kind == RYI_ARG_STR ? soff : noff;
            if ((rc = push_rec(p, &r)))
                return push_failed(p, rc, file, tok, err);
            break;
        }
        }
    }
}

/* Turns the records into views once every buffer has stopped moving. */
static int make_views(ryi_parser *p)
{
    size_t cv = (size_t)p->capviews;
    if (grow((void **)&p->views, &cv, (size_t)p->nrecs + 1, sizeof *p->views) || cv > INT_MAX ||
        grow((void **)&p->strptrs, &p->capptrs, p->nstrs + 1, sizeof *p->strptrs))
        return -1;
    p->capviews = (int)cv;
    for (size_t k = 0; k < p->nstrs; k++)
        p->strptrs[k] = p->chars + p->stroffs[k];
    for (int k = 0; k < p->nrecs; k++) {
        const argrec *r = &p->recs[k];
        ryi_arg *a = &p->views[k];
        a->kind = r->kind;
        a->is_array = r->is_array;
        a->n = r->n;
        a->line = r->line;
        a->col = r->col;
        a->num = r->kind == RYI_ARG_NUM && p->nums ? p->nums + r->off : NULL;
        a->str = r->kind == RYI_ARG_STR ? p->strptrs + r->off : NULL;
    }
    return 0;
}

static int running(const ryi_parser *p)
{
    return p->nconds == 0 || p->conds[p->nconds - 1].active;
}

/* ------------------------------------------------------- control requests */

static int cond_request(ryi_parser *p, ryi_req *q, int which)
{
    /* which: 0 IfBegin, 1 ElseIf, 2 Else, 3 IfEnd */
    const char *expr = NULL;
    int rc = RY_OK;
    if (which <= 1 && (rc = ryi_req_string(q, "expression", &expr)))
        return rc;
    if ((rc = ryi_req_done(q)))
        return rc;
    if (which == 0) {
        size_t cap = (size_t)p->capconds;
        if (grow((void **)&p->conds, &cap, (size_t)p->nconds + 1, sizeof *p->conds) || cap > INT_MAX)
            return ryi_req_fail(q, NULL, RY_ENOMEM, "out of memory");
        p->capconds = (int)cap;
        cond c = {running(p), 0, 0, q->loc};
        p->conds[p->nconds++] = c;
    } else if (p->nconds == 0) {
        return ryi_req_fail(q, NULL, RY_EPARSE, "expected IfBegin before %s", q->name);
    }
    cond *c = &p->conds[p->nconds - 1];
    if (which == 3) {
        p->nconds--;
        return RY_OK;
    }
    if (which == 2) {
        c->active = c->parent && !c->taken;
        c->taken |= c->active;
        return RY_OK;
    }
    c->active = 0;
    if (c->parent && !c->taken) {
        int t;
        char why[160];
        if (ryi_expr_eval(expr, q->ri, q->log, &q->loc, &t, why, sizeof why) != 0)
            return ryi_req_fail(q, &q->args[0], RY_EPARSE, "cannot evaluate \"%.80s\": %s", expr,
                                why);
        c->active = t;
        c->taken = t;
    }
    return RY_OK;
}

/* Returns 1 if the loop handled the request itself. */
static int control(ryi_parser *p, ryi_req *q, int *rc)
{
    static const char *conds[] = {"IfBegin", "ElseIf", "Else", "IfEnd"};
    for (int k = 0; k < 4; k++)
        if (strcmp(q->name, conds[k]) == 0) {
            *rc = p->skip_depth ? RY_OK : cond_request(p, q, k);
            return 1;
        }
    static const struct { const char *begin, *end; } skips[] = {{"ArchiveBegin", "ArchiveEnd"}};
    for (int k = 0; k < 1; k++) {
        if (strcmp(q->name, skips[k].begin) == 0) {
            if (p->skip_depth == 0 && running(p)) {
                ryi_req_warn_once(q, "request", "%s is not supported: its body is skipped and "
                                  "not instanced", q->name);
                p->skip_end = skips[k].end;
                p->skip_depth = 1;
                p->skip_loc = q->loc;
            } else if (p->skip_depth && strcmp(p->skip_end, skips[k].end) == 0) {
                p->skip_depth++;
            }
            *rc = RY_OK;
            return 1;
        }
        if (strcmp(q->name, skips[k].end) == 0) {
            if (p->skip_depth && strcmp(p->skip_end, skips[k].end) == 0)
                p->skip_depth--;
            else if (!p->skip_depth && running(p))
                ryi_req_warn_once(q, "unmatched", "%s without %s is ignored", q->name,
                                  skips[k].begin);
            *rc = RY_OK;
            return 1;
        }
    }
    if (p->skip_depth || !running(p)) {
        *rc = RY_OK;
        return 1;
    }
    if (strcmp(q->name, "MotionBegin") == 0) {
        ryi_req_warn_once(q, "request", "motion blur is not supported: only the first sample of "
                          "each motion block is used");
        p->in_motion = 1;
        p->motion_ran = 0;
        *rc = RY_OK;
        return 1;
    }
    if (strcmp(q->name, "MotionEnd") == 0) {
        p->in_motion = 0;
        *rc = RY_OK;
        return 1;
    }
    if (p->in_motion) {
        if (p->motion_ran) {
            *rc = RY_OK;
            return 1;
        }
        p->motion_ran = 1;
    }
    return 0;
}

/* ------------------------------------------------------------- the loop */

static int parse_lexer(ryi_parser *p, ryi_lex *lx, const char *file, ry_err *err)
{
    ryi_token tok;
    int rc = ryi_lex_next(lx, &tok, err);
    int conds_at_start = p->nconds;
    while (rc == RY_OK && tok.kind != RYI_TK_EOF) {
        if (tok.kind != RYI_TK_NAME) {
            char d[96];
            return ry_errf(err, RY_EPARSE, "%s:%d:%d: expected a request name, got %s", file,
                           tok.line, tok.col, ryi_tk_describe(&tok, d, sizeof d));
        }
        char name[64];
        size_t n = tok.len < sizeof name - 1 ? tok.len : sizeof name - 1;
        memcpy(name, tok.text, n);
        name[n] = 0;
        ryi_req q;
        memset(&q, 0, sizeof q);
        q.name = name;
        q.loc.file = file;
        q.loc.line = tok.line;
        q.loc.col = tok.col;
        q.ri = p->ri;
        q.parser = p;
        q.log = p->log;
        q.err = err;
        if ((rc = collect(p, lx, &tok, err)))
            return rc;
        if (make_views(p))
            return ry_errf(err, RY_ENOMEM, "%s:%d: out of memory", file, q.loc.line);
        q.args = p->views;
        q.nargs = p->nrecs;
        int handled = control(p, &q, &rc);
        if (rc)
            return rc;
        if (handled)
            continue;
        ryi_req_fn fn = ryi_req_find(name);
        if (!fn && p->unknown_fails)
            return ry_errf(err, RY_EPARSE, "%s:%d:%d: unknown request \"%s\" (an error with "
                           "--strict)", file, q.loc.line, q.loc.col, name);
        if (!fn) {
            char key[96];
            snprintf(key, sizeof key, "rib:unknown:%s", name);
            ry_log_warn_once(p->log, key, file, q.loc.line, q.loc.col,
                             "unknown request \"%s\" is ignored", name);
            continue;
        }
        if ((rc = fn(&q)))
            return rc;
        if (ryi_ri_stop(p->ri))
            return RY_OK;
    }
    if (rc)
        return rc;
    p->eof_line = tok.line;
    p->eof_col = tok.col;
    if (p->nconds > conds_at_start) {
        const cond *c = &p->conds[p->nconds - 1];
        ry_log_warn(p->log, c->loc.file, c->loc.line, 0, "IfBegin is not closed by IfEnd in %s",
                    file);
        p->nconds = conds_at_start;
    }
    return RY_OK;
}

/* A scene file's bytes; `from` is the ReadArchive that names it, if any. */
static char *read_whole(const char *path, size_t *len, ry_err *err, const ryi_loc *from)
{
    char where[600] = "";
    if (from)
        snprintf(where, sizeof where, "%s:%d:%d: ReadArchive: ", from->file, from->line, from->col);
    return ry_text_read(path, where, len, err);
}

static int push_file(ryi_parser *p, const char *name)
{
    openfile *nf = realloc(p->files, (size_t)(p->nfiles + 1) * sizeof *nf);
    if (!nf)
        return -1;
    p->files = nf;
    char *canon = realpath(name, NULL);
    nf[p->nfiles].name = strdup(name);
    nf[p->nfiles].canon = canon ? canon : strdup(name);
    if (!nf[p->nfiles].name || !nf[p->nfiles].canon) {
        free(nf[p->nfiles].name);
        free(nf[p->nfiles].canon);
        return -1;
    }
    p->nfiles++;
    return 0;
}

static void pop_file(ryi_parser *p)
{
    p->nfiles--;
    free(p->files[p->nfiles].name);
    free(p->files[p->nfiles].canon);
}

/* Reads one file's bytes in place; the name is pushed on the file stack. */
static int parse_bytes(ryi_parser *p, const char *name, const char *data, size_t len, ry_err *err)
{
    const char *file = ryi_ri_intern(p->ri, name);
    if (!file || push_file(p, name))
        return ry_errf(err, RY_ENOMEM, "%s: out of memory", name);
    ryi_lex *lx;
    int skipping = p->skip_depth, defining = ryi_ri_object_open(p->ri, NULL);
    int rc = ryi_lex_new(file, data, len, &lx, err);
    if (rc == RY_OK) {
        rc = parse_lexer(p, lx, file, err);
        ryi_lex_free(lx);
    }
    /* a body opened in this file must close in it: an archive's unclosed
     * ArchiveBegin or ObjectBegin would otherwise swallow the rest of the
     * file that read it */
    ryi_loc ob;
    if (rc == RY_OK && p->skip_depth > 0 && !skipping)
        rc = ry_errf(err, RY_EPARSE, "%s:%d:%d: the body begun here is not closed before the end "
                     "of %s (no %s)", p->skip_loc.file, p->skip_loc.line, p->skip_loc.col, name,
                     p->skip_end);
    else if (rc == RY_OK && !defining && ryi_ri_object_open(p->ri, &ob))
        rc = ry_errf(err, RY_EPARSE, "%s:%d:%d: the body begun here is not closed before the end "
                     "of %s (no ObjectEnd)", ob.file, ob.line, ob.col, name);
    pop_file(p);
    return rc;
}

static int is_file(const char *path)
{
    struct stat st;
    return stat(path, &st) == 0 && S_ISREG(st.st_mode);
}

static int ends_with_obj(const char *s)
{
    size_t n = strlen(s);
    return n >= 4 && s[n - 4] == '.' && tolower((unsigned char)s[n - 3]) == 'o' &&
           tolower((unsigned char)s[n - 2]) == 'b' && tolower((unsigned char)s[n - 1]) == 'j';
}

/* Tries dir/name for each entry of a ':'-separated path; 1 and out if found. */
static int search(const char *path, const char *name, char *out, size_t n, char *tried, size_t nt)
{
    for (const char *s = path; s && *s;) {
        const char *e = strchr(s, ':');
        size_t len = e ? (size_t)(e - s) : strlen(s);
        if (len > 0) {
            snprintf(out, n, "%.*s/%s", (int)len, s, name);
            size_t tl = strlen(tried);
            snprintf(tried + tl, nt - tl, "%s%.*s", tl ? ", " : "", (int)len, s);
            if (is_file(out))
                return 1;
        }
        s = e ? e + 1 : NULL;
    }
    return 0;
}

int ryi_parse_archive(ryi_parser *p, const ryi_loc *loc, const char *archive, ry_err *err)
{
    if (p->forbid_archives)
        return ry_errf(err, RY_EINVAL, "%s:%d:%d: ReadArchive: archives are not allowed here (\"%.200s\")",
                       loc->file, loc->line, loc->col, archive);
    char name[1024], path[2048], tried[1024] = "";
    if (strlen(archive) >= sizeof name)
        return ry_errf(err, RY_EINVAL, "%s:%d:%d: ReadArchive: archive name is too long", loc->file,
                       loc->line, loc->col);
    strcpy(name, archive); /* the argument buffers are reused below */
    int found = 0;
    if (name[0] == '/') {
        snprintf(path, sizeof path, "%s", name);
        found = is_file(path);
        snprintf(tried, sizeof tried, "absolute path");
    } else {
        /* 1: beside the including file, 2: Option "searchpath" "archive",
         * 3: the caller's archive path, 4: the current directory. */
        char dir[1024] = ".";
        const char *slash = strrchr(loc->file, '/');
        if (slash)
            snprintf(dir, sizeof dir, "%.*s", (int)(slash - loc->file), loc->file);
        if (slash == loc->file)
            strcpy(dir, "/");
        found = search(dir, name, path, sizeof path, tried, sizeof tried) ||
                search(ryi_ri_archive_path(p->ri), name, path, sizeof path, tried, sizeof tried) ||
                search(p->cli_archive_path, name, path, sizeof path, tried, sizeof tried);
        if (!found && is_file(name)) {
            snprintf(path, sizeof path, "%s", name);
            found = 1;
        }
    }
    if (!found)
        return ry_errf(err, RY_EIO, "%s:%d:%d: ReadArchive: cannot find archive \"%s\" (looked in %s%s)",
                       loc->file, loc->line, loc->col, name, tried,
                       name[0] == '/' ? "" : ", the current directory");
    if (++p->archive_reads > p->max_archive_reads) /* OBJ archives count too */
        return ry_errf(err, RY_EINVAL,
                       "%s:%d:%d: ReadArchive: more than %ld archives read for one scene file "
                       "(archives that each read others many times?), reading \"%s\"",
                       loc->file, loc->line, loc->col, p->max_archive_reads, path);
    if (ends_with_obj(path))
        return ryi_geom_obj(p->ri, loc, path, err);
    char *canon = realpath(path, NULL);
    for (int k = 0; k < p->nfiles; k++)
        if (canon && strcmp(p->files[k].canon, canon) == 0) {
            char chain[1024] = "";
            for (int j = k; j < p->nfiles; j++) {
                size_t l = strlen(chain);
                snprintf(chain + l, sizeof chain - l, "%s -> ", p->files[j].name);
            }
            size_t l = strlen(chain);
            snprintf(chain + l, sizeof chain - l, "%.900s", path);
            free(canon);
            return ry_errf(err, RY_EINVAL, "%s:%d:%d: ReadArchive: include loop: %s", loc->file,
                           loc->line, loc->col, chain);
        }
    free(canon);
    if (p->nfiles > p->max_depth)
        return ry_errf(err, RY_EINVAL,
                       "%s:%d:%d: ReadArchive: archives nested deeper than %d (reading \"%s\")",
                       loc->file, loc->line, loc->col, p->max_depth, path);
    size_t len;
    char *data = read_whole(path, &len, err, loc);
    if (!data)
        return err ? err->code : RY_EIO;
    int rc = parse_bytes(p, path, data, len, err);
    free(data);
    return rc;
}

/* ------------------------------------------------------------ entry points */

static void parser_free(ryi_parser *p)
{
    while (p->nfiles > 0)
        pop_file(p);
    free(p->files);
    free(p->nums);
    free(p->chars);
    free(p->stroffs);
    free(p->recs);
    free(p->views);
    free(p->strptrs);
    free(p->conds);
    free(p->cli_archive_path);
    ryi_ri_free(p->ri);
}

int ry_rib_read_buffer(const char *name, const char *data, size_t len, const ry_rib_opts *opts,
                       ry_rib_frame_fn fn, void *ud, ry_log *log, ry_err *err)
{
    ryi_parser p;
    memset(&p, 0, sizeof p);
    if (!name)
        name = "<buffer>";
    p.log = log;
    p.max_depth = opts && opts->max_include_depth > 0 ? opts->max_include_depth : DEFAULT_MAX_DEPTH;
    p.max_archive_reads = opts && opts->max_archive_reads > 0 ? opts->max_archive_reads
                                                               : DEFAULT_MAX_ARCHIVE_READS;
    p.max_numbers = opts && opts->max_request_numbers > 0 ? opts->max_request_numbers
                                                           : MAX_REQUEST_NUMBERS;
    p.forbid_archives = opts && opts->forbid_archives;
    p.unknown_fails = opts && opts->unknown_fails;
    p.ri = ryi_ri_new(opts, fn, ud, log);
    if (!p.ri || (opts && opts->archive_path && !(p.cli_archive_path = strdup(opts->archive_path)))) {
        parser_free(&p);
        return ry_errf(err, RY_ENOMEM, "%s: out of memory", name);
    }
    int rc = parse_bytes(&p, name, data, len, err);
    if (rc == RY_OK && !ryi_ri_stop(p.ri)) {
        const char *file = ryi_ri_intern(p.ri, name);
        ryi_loc end = {file ? file : name, p.eof_line, p.eof_col};
        rc = ryi_ri_finish(p.ri, &end, err);
    }
    if (rc == RY_OK)
        rc = ryi_ri_stop(p.ri);
    parser_free(&p);
    return rc;
}

int ry_rib_read_file(const char *path, const ry_rib_opts *opts, ry_rib_frame_fn fn, void *ud,
                     ry_log *log, ry_err *err)
{
    size_t len;
    char *data = read_whole(path, &len, err, NULL);
    if (!data)
        return err ? err->code : RY_EIO;
    int rc = ry_rib_read_buffer(path, data, len, opts, fn, ud, log, err);
    free(data);
    return rc;
}
