/* grid.c: allocation of grid arrays and lattice normals. */
#include "grid.h"

#include <stdlib.h>
#include <string.h>

#include "err.h"

#define VEC_VARS (RY_VAR_P | RY_VAR_N | RY_VAR_NG | RY_VAR_DPDU | RY_VAR_DPDV | RY_VAR_I | \
                  RY_VAR_CS | RY_VAR_OS | RY_VAR_CI | RY_VAR_OI)

static int alloc_vec(ry_vec3 **p, int n)
{
    if (*p)
        return 0;
    *p = malloc((size_t)n * sizeof **p);
    return *p ? 0 : RY_ENOMEM;
}

static int alloc_float(float **p, int n)
{
    if (*p)
        return 0;
    *p = malloc((size_t)n * sizeof **p);
    return *p ? 0 : RY_ENOMEM;
}

int ry_grid_require(ry_grid *g, uint32_t vars)
{
    int n = g->npts, rc = 0;
    if (vars & RY_VAR_P) rc |= alloc_vec(&g->P, n);
    if (vars & RY_VAR_N) rc |= alloc_vec(&g->N, n);
    if (vars & RY_VAR_NG) rc |= alloc_vec(&g->Ng, n);
    if (vars & RY_VAR_DPDU) rc |= alloc_vec(&g->dPdu, n);
    if (vars & RY_VAR_DPDV) rc |= alloc_vec(&g->dPdv, n);
    if (vars & RY_VAR_I) rc |= alloc_vec(&g->I, n);
    if (vars & RY_VAR_CS) rc |= alloc_vec(&g->Cs, n);
    if (vars & RY_VAR_OS) rc |= alloc_vec(&g->Os, n);
    if (vars & RY_VAR_CI) rc |= alloc_vec(&g->Ci, n);
    if (vars & RY_VAR_OI) rc |= alloc_vec(&g->Oi, n);
    if (vars & RY_VAR_UV) {
        rc |= alloc_float(&g->u, n);
        rc |= alloc_float(&g->v, n);
    }
    if (vars & RY_VAR_ST) {
        rc |= alloc_float(&g->s, n);
        rc |= alloc_float(&g->t, n);
    }
    if (rc)
        return RY_ENOMEM;
    g->vars |= vars | RY_VAR_FACEID;
    return 0;
}

int ry_grid_alloc(ry_grid *g, int nu, int nv, uint32_t vars)
{
    memset(g, 0, sizeof *g);
    if (nu < 1 || nv < 1 || nu > 4096 || nv > 4096)
        return RY_EINVAL;
    g->nu = nu;
    g->nv = nv;
    g->npts = (nu + 1) * (nv + 1);
    int rc = ry_grid_require(g, vars);
    if (rc)
        ry_grid_free(g);
    return rc;
}

ry_aov *ry_grid_aov(ry_grid *g, const char *name, int nfloats)
{
    for (int k = 0; k < g->naov; k++)
        if (strcmp(g->aov[k].name, name) == 0)
            return g->aov[k].nfloats == nfloats ? &g->aov[k] : NULL;
    if (nfloats < 1 || nfloats > 16 || strlen(name) >= sizeof g->aov[0].name)
        return NULL;
    ry_aov *na = realloc(g->aov, (size_t)(g->naov + 1) * sizeof *na);
    if (!na)
        return NULL;
    g->aov = na;
    ry_aov *a = &g->aov[g->naov];
    memset(a, 0, sizeof *a);
    strcpy(a->name, name);
    a->nfloats = nfloats;
    a->data = calloc((size_t)g->npts * nfloats, sizeof(float));
    if (!a->data)
        return NULL;
    g->naov++;
    return a;
}

const ry_aov *ry_grid_find_aov(const ry_grid *g, const char *name)
{
    for (int k = 0; k < g->naov; k++)
        if (strcmp(g->aov[k].name, name) == 0)
            return &g->aov[k];
    return NULL;
}

void ry_grid_free(ry_grid *g)
{
    free(g->P); free(g->N); free(g->Ng); free(g->dPdu); free(g->dPdv); free(g->I);
    free(g->u); free(g->v); free(g->s); free(g->t);
    free(g->Cs); free(g->Os); free(g->Ci); free(g->Oi);
    for (int k = 0; k < g->naov; k++)
        free(g->aov[k].data);
    free(g->aov);
    memset(g, 0, sizeof *g);
}

size_t ry_grid_bytes(const ry_grid *g)
{
    size_t nvec = 0, nflt = 0;
    const ry_vec3 *vecs[] = {g->P, g->N, g->Ng, g->dPdu, g->dPdv, g->I, g->Cs, g->Os, g->Ci, g->Oi};
    for (size_t k = 0; k < sizeof vecs / sizeof *vecs; k++)
        nvec += vecs[k] != NULL;
    nflt += (g->u != NULL) + (g->v != NULL) + (g->s != NULL) + (g->t != NULL);
    for (int k = 0; k < g->naov; k++)
        nflt += (size_t)g->aov[k].nfloats;
    return (size_t)g->npts * (nvec * sizeof(ry_vec3) + nflt * sizeof(float)) + sizeof *g;
}

/* A difference d along one lattice direction that is next to nothing
 * beside the other, e (a row or column collapsed to a point: a sphere's
 * pole, a disk's centre, once displaced), carries no direction, only
 * rounding noise. */
static int collapsed(ry_vec3 d, ry_vec3 e) { return ry_dot(d, d) <= 1e-8f * ry_dot(e, e); }

/* The derivative along a row or column of n+1 points P[0], P[s], ...,
 * P[n*s] at point i, times twice the step: central inside; on the border
 * the one-sided difference of second order, (-3 P0 + 4 P1 - P2), as
 * accurate as the central one.  The first-order P1 - P0 is off by half a
 * step times the curvature, with the opposite sign on the grid across the
 * edge, so two grids of a displaced surface differed in normal along
 * every edge they share: a lighting seam (t_dice.c: 7 degrees between
 * two 8 x 8 grids of a sine height field where it curves most, now 0.5;
 * their inside points are within 1.5 of the truth).  Both sides now
 * agree to second order, from their own points only.  The price: a
 * displacement that alternates from point to point (noise at the
 * micropolygon rate) tilts border normals twice as far as before. */
static ry_vec3 lattice_diff(const ry_vec3 *P, int s, int n, int i)
{
    if (n <= 0)
        return (ry_vec3){0, 0, 0};
    if (n == 1)
        return ry_scale(ry_sub(P[s], P[0]), 2);
    if (i > 0 && i < n)
        return ry_sub(P[(i + 1) * s], P[(i - 1) * s]);
    int e = i == 0 ? 0 : n, d = i == 0 ? s : -s; /* the border point, inward */
    ry_vec3 r = ry_sub(ry_scale(ry_sub(P[e * s + d], P[e * s]), 4), ry_sub(P[e * s + 2 * d], P[e * s]));
    return i == 0 ? r : ry_scale(r, -1);
}

void ry_grid_lattice_normals(const ry_vec3 *P, int nu, int nv, int flip, ry_vec3 *out)
{
    int w = nu + 1;
    for (int j = 0; j <= nv; j++) {
        for (int i = 0; i <= nu; i++) {
            ry_vec3 a = lattice_diff(P + j * w, 1, nu, i);
            ry_vec3 b = lattice_diff(P + i, w, nv, j);
            /* a collapsed row or column takes its direction from the next
             * one inward, the limit of the surface's own as it nears the
             * point (else the normal there is noise, or zero) */
            if (collapsed(a, b) && nv > 0) {
                int jn = j < nv ? j + 1 : j - 1;
                a = lattice_diff(P + jn * w, 1, nu, i);
            } else if (collapsed(b, a) && nu > 0) {
                int in = i < nu ? i + 1 : i - 1;
                b = lattice_diff(P + in, w, nv, j);
            }
            ry_vec3 n = ry_cross(a, b);
            out[j * w + i] = flip ? ry_scale(n, -1) : n;
        }
    }
}

void ry_grid_normals_from_P(ry_grid *g, int flip)
{
    ry_grid_lattice_normals(g->P, g->nu, g->nv, flip, g->Ng);
}
