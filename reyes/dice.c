/* dice.c: bounds, the split-or-dice decision, and dicing. */
#include "dice.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "err.h"

static int pow2_at_least(float x)
{
    int n = 1;
    while (n < x && n < (1 << 16))
        n <<= 1;
    return n;
}

void ry_plan_decide(const ry_plan_in *in, ry_plan *out)
{
    out->nu = out->nv = 0;
    out->coarse = 0;
    if (in->culled) {
        out->kind = RY_PLAN_CULL;
        return;
    }
    if (in->crosses_eye) {
        if (in->eyesplits >= in->max_eyesplits || in->no_split) {
            out->kind = RY_PLAN_EYE_DROP;
            return;
        }
        out->kind = in->ulen >= in->vlen ? RY_PLAN_SPLIT_U : RY_PLAN_SPLIT_V;
        return;
    }
    /* Micropolygons of side sqrt(rate) pixels, at most: round up to a power
     * of two so du and dv stay dyadic. */
    float side = sqrtf(in->shading_rate > 1e-6f ? in->shading_rate : 1e-6f);
    int nu = pow2_at_least(in->ulen / side), nv = pow2_at_least(in->vlen / side);
    int gs = in->gridsize > 0 ? in->gridsize : 256;
    if ((long)nu * nv > gs && !in->no_split) {
        out->kind = nu >= nv ? RY_PLAN_SPLIT_U : RY_PLAN_SPLIT_V;
        return;
    }
    /* cannot split: the largest grid allowed, coarsening the direction
     * whose micropolygons are the shorter, so they stay near square */
    while ((long)nu * nv > gs) {
        if (nv == 1 || (nu > 1 && in->ulen / nu < in->vlen / nv))
            nu >>= 1;
        else
            nv >>= 1;
        out->coarse = 1;
    }
    out->kind = RY_PLAN_DICE;
    out->nu = nu;
    out->nv = nv;
}

#define MAX_HULL 4096

int ry_prim_bound(const ry_robj *o, const ry_prim *p, const ry_camera *cam, float margin,
                  ry_rbound *out)
{
    ry_vec3 stack_pts[256], *pts = stack_pts;
    int n = o->ops->hull(o, p->face, p->u0, p->u1, p->v0, p->v1, pts, 256);
    if (n > 256) {
        if (n > MAX_HULL)
            return RY_EINVAL;
        pts = malloc((size_t)n * sizeof *pts);
        if (!pts)
            return RY_ENOMEM;
        n = o->ops->hull(o, p->face, p->u0, p->u1, p->v0, p->v1, pts, n);
    }
    if (n <= 0) {
        if (pts != stack_pts)
            free(pts);
        return n < 0 ? n : RY_EINVAL;
    }
    ry_box3 b = ry_box_empty();
    for (int k = 0; k < n; k++)
        ry_box_add(&b, ry_xform_point(&o->to_camera, pts[k]));
    if (pts != stack_pts)
        free(pts);
    float d = o->dbound;
    b.lo = ry_sub(b.lo, ry_v3(d, d, d));
    b.hi = ry_add(b.hi, ry_v3(d, d, d));
    out->cam = b;
    out->culled = 0;
    out->crosses_eye = 0;
    if (b.hi.z < cam->near_clip || b.lo.z > cam->far_clip) {
        out->culled = 1;
        return 0;
    }
    float eye = cam->proj == RY_PROJ_PERSPECTIVE ? fmaxf(cam->near_clip * 0.5f, 1e-6f) : -INFINITY;
    if (b.lo.z <= eye) {
        /* No projection for a box that reaches the eye, but the four side
         * planes of the view pass through the eye: a box wholly outside
         * one of them is out of view, behind the eye or not.  Without this
         * the eye splits go on through the whole width of a ground plane,
         * doubling the work every two, instead of only where it is seen. */
        float k = cam->inv_tan;
        float xl = cam->x0 - margin - cam->ox, xr = cam->x1 + margin - cam->ox;
        float yl = cam->y0 - margin - cam->oy, yh = cam->y1 + margin - cam->oy;
        int in[4] = {0, 0, 0, 0};
        for (int c = 0; c < 8; c++) {
            ry_vec3 q = ry_v3(c & 1 ? b.hi.x : b.lo.x, c & 2 ? b.hi.y : b.lo.y,
                              c & 4 ? b.hi.z : b.lo.z);
            /* raster x = k x sx / z + ox, so for z > 0, x0 <= raster x is
             * k x sx >= (x0 - ox) z; the same for the other three sides */
            float rx = k * q.x * cam->sx, ry = k * q.y * cam->sy;
            in[0] |= rx >= xl * q.z;
            in[1] |= rx <= xr * q.z;
            in[2] |= ry >= yl * q.z;
            in[3] |= ry <= yh * q.z;
        }
        if (!in[0] || !in[1] || !in[2] || !in[3]) {
            out->culled = 1;
            return 0;
        }
        out->crosses_eye = 1;
        return 0;
    }
    float x0 = INFINITY, x1 = -INFINITY, y0 = INFINITY, y1 = -INFINITY;
    for (int k = 0; k < 8; k++) {
        ry_vec3 c = ry_v3(k & 1 ? b.hi.x : b.lo.x, k & 2 ? b.hi.y : b.lo.y, k & 4 ? b.hi.z : b.lo.z);
        ry_vec3 r = ry_camera_raster(cam, c);
        x0 = fminf(x0, r.x); x1 = fmaxf(x1, r.x);
        y0 = fminf(y0, r.y); y1 = fmaxf(y1, r.y);
    }
    out->x0 = x0; out->x1 = x1; out->y0 = y0; out->y1 = y1;
    if (x1 < cam->x0 - margin || x0 > cam->x1 + margin || y1 < cam->y0 - margin ||
        y0 > cam->y1 + margin)
        out->culled = 1;
    return 0;
}

#define TEST 4 /* test grid points per side */

/* What the lattice a plan would dice looks like in raster space: its
 * longest side along u and along v, and the longest side and largest
 * micropolygon area of the lattice with half the rate along u (every
 * other column; dyadic, so those are points of this lattice) and along v. */
typedef struct lattice_sizes {
    float su, sv;              /* this lattice */
    float su2, area_u2;        /* half the rate along u: its u sides (v sides are sv) */
    float sv2, area_v2;        /* half the rate along v */
    double total, total_u2, total_v2; /* the summed areas of the three lattices' micropolygons */
} lattice_sizes;

static float quad_area(ry_vec3 a, ry_vec3 b, ry_vec3 c, ry_vec3 d)
{
    /* half the cross product of the diagonals: differences first, so the
     * area of a small quad far from the raster origin keeps its digits */
    return 0.5f * fabsf((c.x - a.x) * (d.y - b.y) - (c.y - a.y) * (d.x - b.x));
}

static int lattice_measure(const ry_robj *o, const ry_prim *p, const ry_camera *cam, int nu,
                           int nv, lattice_sizes *ls)
{
    int w = nu + 1, np = w * (nv + 1);
    /* a lattice evaluates from its columns' u and rows' v; single points
     * need every point's pair */
    int grid = o->ops->eval_grid && nv < 512;
    float *u = malloc((size_t)(grid ? w + nv + 1 : 2 * np) * sizeof(float));
    ry_vec3 *P = malloc((size_t)np * sizeof *P);
    if (!u || !P) {
        free(u);
        free(P);
        return RY_ENOMEM;
    }
    float du = (p->u1 - p->u0) / nu, dv = (p->v1 - p->v0) / nv;
    int rc;
    if (grid) {
        float *rows = u + w;
        for (int i = 0; i <= nu; i++)
            u[i] = i == nu ? p->u1 : p->u0 + i * du;
        for (int j = 0; j <= nv; j++)
            rows[j] = j == nv ? p->v1 : p->v0 + j * dv;
        rc = o->ops->eval_grid(o, p->face, nu, nv, u, rows, P, NULL, NULL);
    } else {
        float *v = u + np;
        for (int j = 0; j <= nv; j++)
            for (int i = 0; i <= nu; i++) {
                u[j * w + i] = i == nu ? p->u1 : p->u0 + i * du;
                v[j * w + i] = j == nv ? p->v1 : p->v0 + j * dv;
            }
        rc = o->ops->eval(o, p->face, np, u, v, P, NULL, NULL);
    }
    memset(ls, 0, sizeof *ls);
    if (!rc) {
        for (int k = 0; k < np; k++)
            P[k] = ry_camera_raster(cam, ry_xform_point(&o->to_camera, P[k]));
/* Squared raster lengths (far from float overflow, so no hypotf); the
 * maxima are taken squared and rooted once, which gives the same floats
 * as rooting each (sqrtf is monotonic and correctly rounded).  Each
 * maximum visits its sides row by row, left to right. */
#define SIDE(a, b) (((b).x - (a).x) * ((b).x - (a).x) + ((b).y - (a).y) * ((b).y - (a).y))
        float su = 0, sv = 0, su2 = 0, sv2 = 0, au2 = 0, av2 = 0;
        double tot = 0, tu2 = 0, tv2 = 0;
        for (int j = 0; j <= nv; j++) {
            const ry_vec3 *r = P + (size_t)j * w, *up = r + w, *up2 = r + 2 * w;
            for (int i = 0; i < nu; i++)
                su = ry_maxf(su, SIDE(r[i], r[i + 1]));
            if (j < nv)
                for (int i = 0; i <= nu; i++)
                    sv = ry_maxf(sv, SIDE(r[i], up[i]));
            if (j < nv)
                for (int i = 0; i < nu; i++)
                    tot += quad_area(r[i], r[i + 1], up[i + 1], up[i]);
            if (nu >= 2)
                for (int i = 0; i < nu; i += 2) {
                    su2 = ry_maxf(su2, SIDE(r[i], r[i + 2]));
                    if (j < nv) {
                        float a = quad_area(r[i], r[i + 2], up[i + 2], up[i]);
                        au2 = ry_maxf(au2, a);
                        tu2 += a;
                    }
                }
            if (nv >= 2 && j % 2 == 0 && j < nv) {
                for (int i = 0; i <= nu; i++)
                    sv2 = ry_maxf(sv2, SIDE(r[i], up2[i]));
                for (int i = 0; i < nu; i++) {
                    float a = quad_area(r[i], r[i + 1], up2[i + 1], up2[i]);
                    av2 = ry_maxf(av2, a);
                    tv2 += a;
                }
            }
        }
#undef SIDE
        ls->su = sqrtf(su);
        ls->sv = sqrtf(sv);
        ls->su2 = sqrtf(su2);
        ls->sv2 = sqrtf(sv2);
        ls->area_u2 = au2;
        ls->area_v2 = av2;
        ls->total = tot;
        ls->total_u2 = tu2;
        ls->total_v2 = tv2;
    }
    free(u);
    free(P);
    return rc;
}

/* The test grid sees chords; foreshortening and curvature can make some
 * micropolygons longer than the average.  Measure the planned lattice
 * itself and double the rate along a direction whose longest side is too
 * long (splitting instead when the grid would outgrow the limit), so no
 * micropolygon side exceeds sqrt(rate) pixels before displacement.
 *
 * ShadingRate is an area, though, and with power-of-two rates sides of at
 * most sqrt(rate) leave micropolygons of a quarter to all of that area.
 * So then halve the rate along the shorter direction if the lattice that
 * gives still has no micropolygon larger than the rate and no side longer
 * than sqrt(2 rate): areas end up between half and all of the rate, with
 * about a third fewer micropolygons to shade and hide.  Still a pure
 * function of the primitive. */
static int verify_rates(const ry_robj *o, const ry_prim *p, const ry_camera *cam,
                        float shading_rate, int gridsize, int no_split, ry_plan *pl)
{
    float rate = shading_rate > 1e-6f ? shading_rate : 1e-6f;
    float side = sqrtf(rate) * 1.00005f, long_side = sqrtf(2 * rate) * 1.00005f;
    float area = rate * 1.00005f;
    int gs = gridsize > 0 ? gridsize : 256;
    for (int round = 0; round < 8; round++) {
        lattice_sizes ls;
        int rc = lattice_measure(o, p, cam, pl->nu, pl->nv, &ls);
        if (rc)
            return rc;
        int nu = pl->nu * (ls.su > side ? 2 : 1), nv = pl->nv * (ls.sv > side ? 2 : 1);
        if (nu == pl->nu && nv == pl->nv) {
            /* and the coarser lattice must still cover what this one does
             * (half of it at least): across a sphere from pole to pole, a
             * single row of micropolygons has all its points at the poles
             * and no area, and a sphere 13 pixels across vanished at
             * ShadingRate 64 */
            int cu = pl->nu >= 2 && ls.area_u2 <= area && ls.su2 <= long_side &&
                     ls.total_u2 >= 0.5 * ls.total;
            int cv = pl->nv >= 2 && ls.area_v2 <= area && ls.sv2 <= long_side &&
                     ls.total_v2 >= 0.5 * ls.total;
            if (cu && cv) {
                /* the one that keeps micropolygons squarer */
                cu = ry_maxf(ls.su2, ls.sv) <= ry_maxf(ls.su, ls.sv2);
                cv = !cu;
            }
            if (cu)
                pl->nu /= 2;
            else if (cv)
                pl->nv /= 2;
            return 0;
        }
        if ((long)nu * nv > gs) {
            if (no_split) { /* as fine as the grid size allows */
                pl->coarse = 1;
                return 0;
            }
            pl->kind = nu > pl->nu && (nu >= nv || nv == pl->nv) ? RY_PLAN_SPLIT_U : RY_PLAN_SPLIT_V;
            pl->nu = pl->nv = 0;
            return 0;
        }
        pl->nu = nu;
        pl->nv = nv;
    }
    return 0;
}

int ry_prim_plan(const ry_robj *o, const ry_prim *p, const ry_camera *cam,
                 const ry_rbound *b, float shading_rate, int gridsize, int max_eyesplits,
                 ry_plan *out)
{
    ry_plan_in in;
    memset(&in, 0, sizeof in);
    in.shading_rate = shading_rate;
    in.gridsize = gridsize;
    in.eyesplits = p->eyesplits;
    in.max_eyesplits = max_eyesplits;
    in.culled = b->culled;
    in.crosses_eye = b->crosses_eye;
    in.no_split = !ry_prim_can_split(p);
    if (!in.culled) {
        float u[TEST * TEST], v[TEST * TEST];
        ry_vec3 P[TEST * TEST];
        for (int j = 0; j < TEST; j++)
            for (int i = 0; i < TEST; i++) {
                u[j * TEST + i] = p->u0 + (p->u1 - p->u0) * i / (TEST - 1);
                v[j * TEST + i] = p->v0 + (p->v1 - p->v0) * j / (TEST - 1);
            }
        /* a lattice: separable evaluation, where the geometry has it, costs
         * a tenth of sixteen single points */
        float rows[TEST];
        for (int j = 0; j < TEST; j++)
            rows[j] = v[j * TEST];
        int rc = o->ops->eval_grid ? o->ops->eval_grid(o, p->face, TEST - 1, TEST - 1, u, rows, P, NULL, NULL)
                                   : o->ops->eval(o, p->face, TEST * TEST, u, v, P, NULL, NULL);
        if (rc)
            return rc;
        for (int k = 0; k < TEST * TEST; k++) {
            P[k] = ry_xform_point(&o->to_camera, P[k]);
            if (!in.crosses_eye)
                P[k] = ry_camera_raster(cam, P[k]);
        }
        /* Lengths in x, y only (raster) or in 3-D (camera, when crossing). */
        for (int j = 0; j < TEST; j++) {
            float lu = 0, lv = 0;
            for (int i = 0; i + 1 < TEST; i++) {
                ry_vec3 a = ry_sub(P[j * TEST + i + 1], P[j * TEST + i]);
                ry_vec3 c = ry_sub(P[(i + 1) * TEST + j], P[i * TEST + j]);
                if (!in.crosses_eye)
                    a.z = c.z = 0;
                lu += ry_len(a);
                lv += ry_len(c);
            }
            in.ulen = fmaxf(in.ulen, lu);
            in.vlen = fmaxf(in.vlen, lv);
        }
        if (!isfinite(in.ulen) || !isfinite(in.vlen))
            return RY_EINVAL;
    }
    ry_plan_decide(&in, out);
    if (out->kind == RY_PLAN_DICE)
        return verify_rates(o, p, cam, shading_rate, gridsize, in.no_split, out);
    return 0;
}

int ry_prim_can_split(const ry_prim *p)
{
    float mu = 0.5f * (p->u0 + p->u1), mv = 0.5f * (p->v0 + p->v1);
    return p->depth < RY_MAX_SPLIT_DEPTH && mu > p->u0 && mu < p->u1 && mv > p->v0 && mv < p->v1;
}

void ry_prim_split(const ry_prim *p, ry_plan_kind how, ry_prim kids[2])
{
    kids[0] = kids[1] = *p;
    kids[0].depth = kids[1].depth = p->depth + 1;
    if (how == RY_PLAN_SPLIT_U) {
        float m = 0.5f * (p->u0 + p->u1);
        kids[0].u1 = kids[1].u0 = m;
    } else {
        float m = 0.5f * (p->v0 + p->v1);
        kids[0].v1 = kids[1].v0 = m;
    }
}

int ry_dice(const ry_robj *o, const ry_prim *p, const ry_camera *cam, int nu, int nv,
            uint32_t vars, ry_grid *g)
{
    vars |= RY_VAR_P | RY_VAR_CI | RY_VAR_OI;
    if (vars & (RY_VAR_N | RY_VAR_NG))
        vars |= RY_VAR_DPDU | RY_VAR_DPDV | RY_VAR_N | RY_VAR_NG;
    /* the two come from one evaluation and are transformed together: a
     * "dPdu" display alone used to leave dPdv NULL, and crash */
    if (vars & (RY_VAR_DPDU | RY_VAR_DPDV))
        vars |= RY_VAR_DPDU | RY_VAR_DPDV;
    int rc = ry_grid_alloc(g, nu, nv, vars | RY_VAR_UV);
    if (rc)
        return rc;
    g->faceid = ry_robj_ptex(o, p->face) + o->faceid_offset;
    g->triangle = o->triangles;
    g->u0 = p->u0;
    g->v0 = p->v0;
    g->du = (p->u1 - p->u0) / nu;
    g->dv = (p->v1 - p->v0) / nv;
    int w = nu + 1;
    for (int j = 0; j <= nv; j++)
        for (int i = 0; i <= nu; i++) {
            /* The last row/column use the rectangle's own end so that the
             * edge is bit-identical to the neighbour's start. */
            g->u[j * w + i] = i == nu ? p->u1 : p->u0 + i * g->du;
            g->v[j * w + i] = j == nv ? p->v1 : p->v0 + j * g->dv;
        }
    if (o->ops->eval_grid) {
        /* the lattice's columns are the first row of u, its rows the first
         * column of v */
        float rows_stack[513], *rows = nv < 512 ? rows_stack : malloc((size_t)(nv + 1) * sizeof *rows);
        if (!rows) {
            ry_grid_free(g);
            return RY_ENOMEM;
        }
        for (int j = 0; j <= nv; j++)
            rows[j] = g->v[j * w];
        rc = o->ops->eval_grid(o, p->face, nu, nv, g->u, rows, g->P, g->dPdu, g->dPdv);
        if (rows != rows_stack)
            free(rows);
    } else {
        rc = o->ops->eval(o, p->face, g->npts, g->u, g->v, g->P, g->dPdu, g->dPdv);
    }
    if (rc) {
        ry_grid_free(g);
        return rc;
    }
    for (int k = 0; k < g->npts; k++)
        g->P[k] = ry_xform_point(&o->to_camera, g->P[k]);
    if (g->dPdu) {
        for (int k = 0; k < g->npts; k++) {
            g->dPdu[k] = ry_xform_vector(&o->to_camera, g->dPdu[k]);
            g->dPdv[k] = ry_xform_vector(&o->to_camera, g->dPdv[k]);
        }
    }
    if (g->Ng) {
        for (int k = 0; k < g->npts; k++) {
            ry_vec3 n = ry_cross(g->dPdu[k], g->dPdv[k]);
            if (o->flip_normals)
                n = ry_scale(n, -1);
            g->Ng[k] = n;
            g->N[k] = n;
        }
    }
    if (g->I) {
        for (int k = 0; k < g->npts; k++)
            g->I[k] = cam->proj == RY_PROJ_PERSPECTIVE ? g->P[k] : ry_v3(0, 0, g->P[k].z);
    }
    if (o->triangles) {
        /* shaders see the triangle's own (u, v); du, dv stay the lattice's */
        int corner = p->face % 3;
        ry_prim_tri_jac(corner, 0.5f * (p->u0 + p->u1), 0.5f * (p->v0 + p->v1), g->uvjac);
        for (int k = 0; k < g->npts; k++)
            ry_prim_tri_uv(corner, g->u[k], g->v[k], &g->u[k], &g->v[k]);
    }
    if (g->s) {
        memcpy(g->s, g->u, (size_t)g->npts * sizeof(float));
        memcpy(g->t, g->v, (size_t)g->npts * sizeof(float));
    }
    const ry_attrs *a = &o->obj->attrs;
    if (g->Cs)
        for (int k = 0; k < g->npts; k++)
            g->Cs[k] = ry_v3(a->color[0], a->color[1], a->color[2]);
    if (g->Os)
        for (int k = 0; k < g->npts; k++)
            g->Os[k] = ry_v3(a->opacity[0], a->opacity[1], a->opacity[2]);
    if (o->pv.n && (rc = ry_pvars_apply(&o->pv, o->osd, ry_robj_ptex(o, p->face), &o->from_camera, g)) != 0) {
        ry_grid_free(g);
        return rc;
    }
    return 0;
}

void ry_stitch_edge(ry_vec3 *R, int first, int stride, int n, float lo, float step,
                    const ry_edge_seg *segs, int nsegs)
{
    for (int k = 0; k < nsegs; k++) {
        float S = segs[k].step;
        if (!(S > 1.5f * step))
            continue; /* the neighbour is as fine or finer: it moves, not us */
        int ratio = (int)(S / step + 0.5f);
        /* index of the segment's start on this edge (may be < 0) */
        int ja = (int)floorf((segs[k].a - lo) / step + 0.5f);
        int jb = (int)floorf((segs[k].b - lo) / step + 0.5f);
        int j0 = ja > 1 ? ja : 1, j1 = jb < n - 1 ? jb : n - 1;
        for (int j = j0; j <= j1; j++) {
            int m = ((j - ja) % ratio + ratio) % ratio;
            if (m == 0)
                continue;
            int jlo = j - m, jhi = jlo + ratio;
            if (jlo < 0)
                jlo = 0;
            if (jhi > n)
                jhi = n;
            float t = (float)(j - jlo) / (float)(jhi - jlo);
            ry_vec3 A = R[first + jlo * stride], B = R[first + jhi * stride];
            R[first + j * stride] = ry_add(A, ry_scale(ry_sub(B, A), t));
        }
    }
}
