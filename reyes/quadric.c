/* quadric.c: the RenderMan quadrics other than the sphere, analytically.
 *
 * Each is a surface of revolution about z: a profile point (r(v), z(v))
 * swept through theta = u * thetamax, P = (r cos theta, r sin theta, z),
 * in the parameterisation of the RenderMan specification (so dPdu x dPdv
 * points the way RenderMan's normals do).  The hyperboloid's profile is a
 * line between two points that need not lie in one plane with z, so it is
 * swept as a point, not as a radius.
 *
 * Bounds: the box of a 5 x 5 lattice of the rectangle holds the bilinear
 * patches between lattice points; the surface strays from them by at most
 * (hu^2 max|P_uu| + hv^2 max|P_vv|) / 8 (the error of bilinear
 * interpolation, whose uv term is exact), with hu, hv the lattice steps,
 * so the box grown by that holds the surface. */
#include <math.h>

#include "prim.h"

typedef struct qframe {
    ry_quadric q;
    float tm; /* thetamax, radians */
} qframe;

static qframe frame_of(const ry_robj *o)
{
    qframe f;
    f.q = o->obj->u.quadric;
    f.tm = f.q.thetamax * (float)M_PI / 180;
    return f;
}

/* Profile point and its derivative along v: x, y (before the sweep), z. */
static void profile(const qframe *f, float v, float *x, float *y, float *z, float *dx, float *dy,
                    float *dz)
{
    const float *p = f->q.p;
    *y = *dy = 0;
    switch (f->q.kind) {
    case RY_Q_CYLINDER:
        *x = p[0], *dx = 0;
        *z = p[1] + v * (p[2] - p[1]), *dz = p[2] - p[1];
        break;
    case RY_Q_CONE:
        *x = p[1] * (1 - v), *dx = -p[1];
        *z = v * p[0], *dz = p[0];
        break;
    case RY_Q_DISK:
        *x = p[1] * (1 - v), *dx = -p[1];
        *z = p[0], *dz = 0;
        break;
    case RY_Q_PARABOLOID: {
        float zmax = p[2] != 0 ? p[2] : 1;
        *z = p[1] + v * (p[2] - p[1]), *dz = p[2] - p[1];
        float t = fmaxf(0, *z / zmax);
        *x = p[0] * sqrtf(t);
        /* dr/dv = rmax / (2 sqrt(z zmax)) dz, infinite at the apex: held at
         * a large finite value there (only normals use it) */
        *dx = t > 0 ? p[0] * 0.5f / sqrtf(t) * (*dz / zmax) : p[0] * 1e3f * (*dz / zmax);
        break;
    }
    case RY_Q_HYPERBOLOID:
        *x = p[0] + v * (p[3] - p[0]), *dx = p[3] - p[0];
        *y = p[1] + v * (p[4] - p[1]), *dy = p[4] - p[1];
        *z = p[2] + v * (p[5] - p[2]), *dz = p[5] - p[2];
        break;
    case RY_Q_TORUS: {
        float ph0 = p[2] * (float)M_PI / 180, dph = (p[3] - p[2]) * (float)M_PI / 180;
        float ph = ph0 + v * dph;
        *x = p[0] + p[1] * cosf(ph), *dx = -p[1] * sinf(ph) * dph;
        *z = p[1] * sinf(ph), *dz = p[1] * cosf(ph) * dph;
        break;
    }
    }
}

static int quadric_eval(const ry_robj *o, int face, int n, const float *u, const float *v,
                        ry_vec3 *P, ry_vec3 *dPdu, ry_vec3 *dPdv)
{
    (void)face;
    qframe f = frame_of(o);
    for (int i = 0; i < n; i++) {
        float x, y, z, dx, dy, dz;
        profile(&f, v[i], &x, &y, &z, &dx, &dy, &dz);
        float th = u[i] * f.tm, c = cosf(th), s = sinf(th);
        P[i] = ry_v3(x * c - y * s, x * s + y * c, z);
        if (dPdu) {
            /* On the axis (a disk's centre, a paraboloid's apex) the sweep
             * stands still and dPdu is zero, and so would the normal be.
             * The profile point just inside gives dPdu its limiting
             * direction; only the direction is used there. */
            float xu = x, yu = y;
            if (x == 0 && y == 0) {
                float zz, ddx, ddy, ddz;
                profile(&f, v[i] < 0.5f ? v[i] + 1e-3f : v[i] - 1e-3f, &xu, &yu, &zz, &ddx, &ddy,
                        &ddz);
            }
            dPdu[i] = ry_v3(-f.tm * (xu * s + yu * c), f.tm * (xu * c - yu * s), 0);
        }
        if (dPdv)
            dPdv[i] = ry_v3(dx * c - dy * s, dx * s + dy * c, dz);
    }
    return 0;
}

/* The largest distance from the z axis over v in [v0, v1]. */
static float max_radius(const qframe *f, float v0, float v1)
{
    float m = 0;
    for (int k = 0; k <= 8; k++) {
        float x, y, z, dx, dy, dz;
        profile(f, v0 + (v1 - v0) * k / 8, &x, &y, &z, &dx, &dy, &dz);
        m = fmaxf(m, sqrtf(x * x + y * y));
    }
    if (f->q.kind == RY_Q_TORUS)
        m = fmaxf(m, fabsf(f->q.p[0]) + fabsf(f->q.p[1])); /* between the samples */
    if (f->q.kind == RY_Q_HYPERBOLOID) { /* the line's nearest approach lies between them */
        const float *p = f->q.p;
        m = fmaxf(m, fmaxf(hypotf(p[0], p[1]), hypotf(p[3], p[4])));
    }
    return m;
}

/* max |P_vv| over [v0, v1]: the profile's own curvature (the sweep adds
 * nothing along v). */
static float max_pvv(const qframe *f, float v0, float v1, int *unbounded)
{
    const float *p = f->q.p;
    *unbounded = 0;
    switch (f->q.kind) {
    case RY_Q_TORUS: {
        float dph = (p[3] - p[2]) * (float)M_PI / 180;
        return fabsf(p[1]) * dph * dph;
    }
    case RY_Q_PARABOLOID: {
        /* r = rmax sqrt(z / zmax): r'' = -rmax / (4 sqrt(zmax) z^1.5) dz^2,
         * largest where z is least; unbounded at the apex */
        float zmax = p[2] != 0 ? fabsf(p[2]) : 1, dz = p[2] - p[1];
        float za = fminf(fabsf(p[1] + v0 * dz), fabsf(p[1] + v1 * dz));
        if (za <= 1e-6f * zmax) {
            *unbounded = 1;
            return 0;
        }
        return fabsf(p[0]) / (4 * sqrtf(zmax) * za * sqrtf(za)) * dz * dz;
    }
    default:
        return 0; /* straight profiles */
    }
}

static int quadric_hull(const ry_robj *o, int face, float u0, float u1, float v0, float v1,
                        ry_vec3 *pts, int max)
{
    if (max < 8)
        return 8;
    qframe f = frame_of(o);
    float rm = max_radius(&f, v0, v1), hu = (u1 - u0) / 4, hv = (v1 - v0) / 4;
    int unbounded;
    float pvv = max_pvv(&f, v0, v1, &unbounded);
    float grow = (hu * hu * f.tm * f.tm * rm + hv * hv * pvv) / 8;
    if (unbounded) /* the paraboloid's apex: the whole circle of the widest radius */
        grow = fmaxf(grow, 2 * rm);
    grow = grow * 1.01f + 1e-6f * (rm + 1);
    return ry_lattice_box(o, face, u0, u1, v0, v1, grow, pts);
}

const ry_geom_ops ry_geom_quadric = {"quadric", quadric_hull, quadric_eval, NULL};
