/* grid.h: shading grids, structure of arrays.
 *
 * A grid is a (nu+1) x (nv+1) lattice of points on one Ptex face, at
 * parameters u = u0 + i*du, v = v0 + j*dv (point index j*(nu+1) + i), with du
 * and dv constant over the grid: the grid lines are the face's own parameter
 * lines, so Ptex texels line up with shading points.  Each variable is its
 * own array and exists only if its bit is set in `vars`; the dicer computes
 * what the bound shaders read (see shader.h) and nothing more.  All
 * positions and directions are in camera space.
 *
 * A grid owns its arrays; ry_grid_free releases them.  Shader outputs that
 * are not standard variables (AOVs) live in `aov`, found by name. */
#ifndef RY_GRID_H
#define RY_GRID_H

#include <stddef.h>
#include <stdint.h>

#include "mathx.h"

enum {
    RY_VAR_P = 1u << 0,
    RY_VAR_N = 1u << 1,     /* shading normal (displaced, interpolated) */
    RY_VAR_NG = 1u << 2,    /* geometric normal */
    RY_VAR_DPDU = 1u << 3,
    RY_VAR_DPDV = 1u << 4,
    RY_VAR_UV = 1u << 5,    /* u and v: the face's parameters */
    RY_VAR_ST = 1u << 6,    /* s and t: texture coordinates (default u, v) */
    RY_VAR_CS = 1u << 7,
    RY_VAR_OS = 1u << 8,
    RY_VAR_CI = 1u << 9,
    RY_VAR_OI = 1u << 10,
    RY_VAR_I = 1u << 11,    /* incident ray direction: P - eye */
    RY_VAR_FACEID = 1u << 12 /* a scalar for the grid, always present */
};

typedef struct ry_aov {
    char name[32];
    int nfloats;  /* per point: 1 float, 3 color/vector */
    float *data;  /* [npts * nfloats] */
} ry_aov;

typedef struct ry_grid {
    int nu, nv;           /* micropolygons in u and v */
    int npts;             /* (nu + 1) * (nv + 1) */
    int faceid;           /* Ptex face id of the face (with the mesh's offset) */
    int triangle;         /* 1 if the face is a Ptex triangle: then the lattice is one
                           * corner quad of it and u, v hold the triangle's (u, v) */
    float u0, v0, du, dv; /* lattice origin and constant steps */
    float uvjac[4];       /* triangles: d(u,v)/d(s,t) at the grid centre */
    uint32_t vars;        /* RY_VAR_* bits of the arrays below that exist */
    ry_vec3 *P, *N, *Ng, *dPdu, *dPdv, *I;
    float *u, *v, *s, *t;
    ry_vec3 *Cs, *Os, *Ci, *Oi;
    ry_aov *aov;
    int naov;
} ry_grid;

/* Allocates the arrays named in vars (others stay NULL) for a grid of
 * nu x nv micropolygons.  Returns 0 or RY_ENOMEM. */
int ry_grid_alloc(ry_grid *g, int nu, int nv, uint32_t vars);
/* Adds arrays for vars not yet present. */
int ry_grid_require(ry_grid *g, uint32_t vars);
/* Finds or creates an AOV array; returns NULL on OOM or a bad size. */
ry_aov *ry_grid_aov(ry_grid *g, const char *name, int nfloats);
const ry_aov *ry_grid_find_aov(const ry_grid *g, const char *name);
void ry_grid_free(ry_grid *g);
/* Bytes held by the grid's arrays (statistics, memory bounds). */
size_t ry_grid_bytes(const ry_grid *g);

/* Geometric normals from the grid's P by differences along the lattice
 * (central inside, one-sided of second order on the border, so grids
 * that share an edge agree there; a row or column collapsed to
 * a point takes its direction from the next one inward), oriented as
 * dPdu x dPdv (flipped when `flip`): the normal of displaced or otherwise
 * moved points.  Requires P; fills Ng.  Not normalised. */
void ry_grid_normals_from_P(ry_grid *g, int flip);
/* The same for the (nu+1) x (nv+1) points P, into out. */
void ry_grid_lattice_normals(const ry_vec3 *P, int nu, int nv, int flip, ry_vec3 *out);

#endif
