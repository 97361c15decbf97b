/* mathx.h: small inline vector and matrix maths.
 *
 * Points and vectors are float triples; transforms are 4x4 float matrices
 * in RenderMan's row-vector convention (p' = p M, translation in row 3), so
 * a RIB "Transform" array maps straight onto m[row][col]. */
#ifndef RY_MATHX_H
#define RY_MATHX_H

#include <math.h>

typedef struct ry_vec3 { float x, y, z; } ry_vec3;

/* min/max that compile to one instruction (fminf/fmaxf honour NaN rules
 * and stay library calls on the hot paths). */
static inline float ry_minf(float a, float b) { return a < b ? a : b; }
static inline float ry_maxf(float a, float b) { return a > b ? a : b; }
typedef struct ry_mat4 { float m[4][4]; } ry_mat4;
typedef struct ry_box3 { ry_vec3 lo, hi; } ry_box3;

static inline ry_vec3 ry_v3(float x, float y, float z) { ry_vec3 r = {x, y, z}; return r; }
static inline ry_vec3 ry_add(ry_vec3 a, ry_vec3 b) { return ry_v3(a.x + b.x, a.y + b.y, a.z + b.z); }
static inline ry_vec3 ry_sub(ry_vec3 a, ry_vec3 b) { return ry_v3(a.x - b.x, a.y - b.y, a.z - b.z); }
static inline ry_vec3 ry_scale(ry_vec3 a, float s) { return ry_v3(a.x * s, a.y * s, a.z * s); }
static inline float ry_dot(ry_vec3 a, ry_vec3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
static inline ry_vec3 ry_cross(ry_vec3 a, ry_vec3 b)
{
    return ry_v3(a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x);
}
static inline float ry_len(ry_vec3 a) { return sqrtf(ry_dot(a, a)); }
static inline ry_vec3 ry_norm(ry_vec3 a)
{
    float l = ry_len(a);
    return l > 0 ? ry_scale(a, 1.0f / l) : a;
}

static inline ry_mat4 ry_mat_identity(void)
{
    ry_mat4 r = {{{1, 0, 0, 0}, {0, 1, 0, 0}, {0, 0, 1, 0}, {0, 0, 0, 1}}};
    return r;
}

/* a then b: p (a b). */
static inline ry_mat4 ry_mat_mul(const ry_mat4 *a, const ry_mat4 *b)
{
    ry_mat4 r;
    for (int i = 0; i < 4; i++)
        for (int j = 0; j < 4; j++) {
            double s = 0;
            for (int k = 0; k < 4; k++)
                s += (double)a->m[i][k] * b->m[k][j];
            r.m[i][j] = (float)s;
        }
    return r;
}

static inline ry_vec3 ry_xform_point(const ry_mat4 *m, ry_vec3 p)
{
    float x = p.x * m->m[0][0] + p.y * m->m[1][0] + p.z * m->m[2][0] + m->m[3][0];
    float y = p.x * m->m[0][1] + p.y * m->m[1][1] + p.z * m->m[2][1] + m->m[3][1];
    float z = p.x * m->m[0][2] + p.y * m->m[1][2] + p.z * m->m[2][2] + m->m[3][2];
    float w = p.x * m->m[0][3] + p.y * m->m[1][3] + p.z * m->m[2][3] + m->m[3][3];
    if (w != 1.0f && w != 0.0f) {
        x /= w;
        y /= w;
        z /= w;
    }
    return ry_v3(x, y, z);
}

static inline ry_vec3 ry_xform_vector(const ry_mat4 *m, ry_vec3 v)
{
    return ry_v3(v.x * m->m[0][0] + v.y * m->m[1][0] + v.z * m->m[2][0],
                 v.x * m->m[0][1] + v.y * m->m[1][1] + v.z * m->m[2][1],
                 v.x * m->m[0][2] + v.y * m->m[1][2] + v.z * m->m[2][2]);
}

/* Normals transform by the inverse transpose: pass the inverse matrix. */
static inline ry_vec3 ry_xform_normal(const ry_mat4 *inv, ry_vec3 n)
{
    return ry_v3(n.x * inv->m[0][0] + n.y * inv->m[0][1] + n.z * inv->m[0][2],
                 n.x * inv->m[1][0] + n.y * inv->m[1][1] + n.z * inv->m[1][2],
                 n.x * inv->m[2][0] + n.y * inv->m[2][1] + n.z * inv->m[2][2]);
}

/* Returns 0 and the inverse, or -1 if m is singular. */
int ry_mat_invert(const ry_mat4 *m, ry_mat4 *out);
ry_mat4 ry_mat_translate(float x, float y, float z);
ry_mat4 ry_mat_scale(float x, float y, float z);
ry_mat4 ry_mat_rotate(float degrees, float ax, float ay, float az);

static inline ry_box3 ry_box_empty(void)
{
    ry_box3 b = {{INFINITY, INFINITY, INFINITY}, {-INFINITY, -INFINITY, -INFINITY}};
    return b;
}
static inline void ry_box_add(ry_box3 *b, ry_vec3 p)
{
    b->lo.x = fminf(b->lo.x, p.x); b->lo.y = fminf(b->lo.y, p.y); b->lo.z = fminf(b->lo.z, p.z);
    b->hi.x = fmaxf(b->hi.x, p.x); b->hi.y = fmaxf(b->hi.y, p.y); b->hi.z = fmaxf(b->hi.z, p.z);
}

#endif
