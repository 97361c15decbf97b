/* rib_int.h: declarations shared by the files of the RIB reader (internal).
 * SPDX-License-Identifier: Apache-2.0
 *
 * The reader is split by job:
 *   rib_lex.c    tokens
 *   rib_parse.c  the request loop: files and archives, collecting a
 *                request's arguments, IfBegin/Else, MotionBegin, dispatch
 *   rib_param.c  decoding arguments: positional values and parameter lists
 *                with their types (inline, Declare'd, standard table)
 *   rib_req.c    the request table: what each request does to the state
 *   rib_geom.c   geometry requests: meshes built, validated, handed over
 *   rib_expr.c   IfBegin expressions
 *   ri.c         the graphics state and the scenes (ri.h)
 *
 * A request arrives as a ryi_req: its name, its place and its arguments as
 * the lexer found them (numbers, strings, arrays).  Arguments point into the
 * parser's buffers and are valid only while the request runs. */
#ifndef RY_RIB_INT_H
#define RY_RIB_INT_H

#include <stddef.h>

#include "ri.h"

typedef enum { RYI_ARG_NUM, RYI_ARG_STR } ryi_argkind;

typedef struct ryi_arg {
    ryi_argkind kind; /* of the values; an empty array counts as numbers */
    int is_array;
    int n;            /* values (1 for a bare number or string) */
    const double *num;
    const char *const *str;
    int line, col;
} ryi_arg;

typedef struct ryi_parser ryi_parser;

typedef struct ryi_req {
    const char *name;
    ryi_loc loc;        /* of the request name */
    const ryi_arg *args;
    int nargs;
    int pos;            /* next argument to decode */
    ryi_ri *ri;
    ryi_parser *parser;
    ry_log *log;
    ry_err *err;
} ryi_req;

typedef int (*ryi_req_fn)(ryi_req *q);

/* rib_req.c: the handler of a request name, or NULL if unknown. */
ryi_req_fn ryi_req_find(const char *name);

/* rib_param.c: positional arguments.  Each takes the next argument(s) and
 * returns 0, or RY_EPARSE with "file:line:col: Request: expected X, got Y"
 * (`what` names the argument in that message). */
int ryi_req_more(const ryi_req *q);                 /* arguments left? */
const ryi_arg *ryi_req_peek(const ryi_req *q);      /* next one or NULL */
int ryi_req_float(ryi_req *q, const char *what, float *out);
int ryi_req_int(ryi_req *q, const char *what, int *out);
/* n numbers, given one by one or in arrays ("Color 1 0 0" = "Color [1 0 0]"). */
int ryi_req_floats(ryi_req *q, const char *what, int n, float *out);
int ryi_req_string(ryi_req *q, const char *what, const char **out);
/* An array (a single bare value counts as an array of one). */
int ryi_req_num_array(ryi_req *q, const char *what, const double **v, int *n);
int ryi_req_str_array(ryi_req *q, const char *what, const char *const **v, int *n);
/* Integers from a number array; *out is malloc'd (NULL when n is 0). */
int ryi_req_int_array(ryi_req *q, const char *what, int **out, int *n);
/* The remaining arguments as "name" value pairs, types resolved.  Fills
 * out (caller frees, also on error). */
int ryi_req_params(ryi_req *q, ry_paramlist *out);
/* Error unless every argument was used. */
int ryi_req_done(ryi_req *q);
/* An error at argument a (or at the request when a is NULL). */
int ryi_req_fail(ryi_req *q, const ryi_arg *a, int code, const char *fmt, ...)
    __attribute__((format(printf, 4, 5)));
/* Warns once per key "request:detail" at the request's place. */
void ryi_req_warn_once(ryi_req *q, const char *detail, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));
/* A number as an int: it must be integral and in range. */
int ryi_to_int(double v, int *out);
/* The standard RenderMan type of a parameter name; 1 if known. */
int ryi_std_decl(const char *name, ry_pdecl *out);

/* rib_parse.c: reads an archive in place, as ReadArchive does (search order
 * in rib.h).  Copies name first: the argument buffers are reused. */
int ryi_parse_archive(ryi_parser *p, const ryi_loc *loc, const char *name, ry_err *err);

/* rib_geom.c: geometry requests. */
int ryi_geom_subdivision_mesh(ryi_req *q);
int ryi_geom_points_polygons(ryi_req *q);
int ryi_geom_points_general_polygons(ryi_req *q);
int ryi_geom_general_polygon(ryi_req *q);
int ryi_geom_polygon(ryi_req *q);
int ryi_geom_quadric(ryi_req *q);
int ryi_geom_sphere(ryi_req *q);
/* An OBJ file read as a Catmull-Clark mesh with the current attributes. */
int ryi_geom_obj(ryi_ri *ri, const ryi_loc *loc, const char *path, ry_err *err);

/* rib_expr.c: evaluates an IfBegin/ElseIf expression.  Returns 0 and
 * *truth, or -1 with the reason in why. */
int ryi_expr_eval(const char *expr, const ryi_ri *ri, ry_log *log, const ryi_loc *loc,
                  int *truth, char *why, size_t nwhy);

#endif
