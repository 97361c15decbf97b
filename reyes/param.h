/* param.h: typed parameter lists, as RIB requests carry them.
 *
 * A ry_param is one "name" value pair after its type has been resolved from
 * an inline declaration ("uniform float width"), a Declare, or the standard
 * table.  Values are stored flat: `count` scalars in f (float, color, point,
 * vector, normal, hpoint, matrix), i (integer) or s (string); exactly one of
 * the three is non-NULL.  A list owns its names and values. */
#ifndef RY_PARAM_H
#define RY_PARAM_H

typedef enum {
    RY_PT_FLOAT, RY_PT_INT, RY_PT_STRING, RY_PT_COLOR, RY_PT_POINT,
    RY_PT_VECTOR, RY_PT_NORMAL, RY_PT_HPOINT, RY_PT_MATRIX
} ry_ptype;

typedef enum {
    RY_PC_CONSTANT, RY_PC_UNIFORM, RY_PC_VARYING, RY_PC_VERTEX,
    RY_PC_FACEVARYING, RY_PC_FACEVERTEX
} ry_pclass;

/* A parsed type declaration such as "uniform float[2]". */
typedef struct ry_pdecl {
    ry_ptype type;
    ry_pclass klass;
    int arraylen; /* 1 unless declared with [n] */
} ry_pdecl;

typedef struct ry_param {
    char *name;
    ry_pdecl decl;
    int count;   /* scalars stored */
    float *f;
    int *i;
    char **s;
} ry_param;

typedef struct ry_paramlist {
    ry_param *p;
    int n;
} ry_paramlist;

/* Scalars per element of a type: 1 float, 3 color/point/vector/normal,
 * 4 hpoint, 16 matrix, 1 int/string. */
int ry_ptype_size(ry_ptype t);
const char *ry_ptype_name(ry_ptype t);
const char *ry_pclass_name(ry_pclass c);

/* Parses "[class] type[ '[' n ']' ]" (e.g. "constant float[2]", "color").
 * Returns 0, or -1 if the text is not a declaration. */
int ry_pdecl_parse(const char *text, ry_pdecl *out);

/* Appends a deep copy of p; returns 0 or -1 on OOM. */
int ry_paramlist_add(ry_paramlist *pl, const ry_param *p);
int ry_paramlist_copy(ry_paramlist *dst, const ry_paramlist *src);
void ry_paramlist_free(ry_paramlist *pl);
void ry_param_free(ry_param *p);

/* Lookup by name; NULL if absent. */
const ry_param *ry_paramlist_find(const ry_paramlist *pl, const char *name);

/* Typed getters with defaults: the default is returned when the parameter is
 * absent or has the wrong kind of values. */
float ry_param_float(const ry_paramlist *pl, const char *name, float dflt);
int ry_param_int(const ry_paramlist *pl, const char *name, int dflt);
const char *ry_param_string(const ry_paramlist *pl, const char *name, const char *dflt);
/* Copies n floats into out when present with at least n values; returns 1 if
 * it did, 0 if it left out as it was. */
int ry_param_floats(const ry_paramlist *pl, const char *name, int n, float *out);

#endif
