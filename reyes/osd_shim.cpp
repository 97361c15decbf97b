/* osd_shim.cpp: the C face of OpenSubdiv (see osd.h); the only file that
 * includes its headers.
 *
 * A ry_osd holds a Far::TopologyRefiner refined adaptively, its
 * Far::PatchTable (Gregory end caps, double precision) with a PatchMap for
 * point lookup, and every control point the patches refer to (refined
 * vertices of all levels, then the end caps' local points) in double.
 * Ptex numbering comes from Far::PtexIndices; Ptex adjacency is computed
 * here from the base mesh because it must follow ptex-format.md §18 exactly
 * (primary/secondary subfaces along a quad's edge), which is a texture-file
 * convention rather than something OpenSubdiv promises.  Per Ptex face we
 * keep the list of patches covering it, so hull queries can visit only the
 * patches overlapping a rectangle.  A grid that falls inside one regular
 * patch is evaluated separably (see "grids" below), anything else point
 * by point through the PatchMap.
 *
 * Everything is built in ry_osd_new and never changed afterwards: the
 * queries are const and need no locks.  Every entry point that allocates
 * or calls into OpenSubdiv catches C++ exceptions and turns them into
 * ry_err codes (the others only read our own arrays). */
#include "osd.h"

#include <opensubdiv/far/patchMap.h>
#include <opensubdiv/far/patchTable.h>
#include <opensubdiv/far/patchTableFactory.h>
#include <opensubdiv/far/primvarRefiner.h>
#include <opensubdiv/far/ptexIndices.h>
#include <opensubdiv/far/topologyDescriptor.h>

#include <algorithm>
#include <climits>
#include <cmath>
#include <cstring>
#include <memory>
#include <new>
#include <vector>

using namespace OpenSubdiv;
typedef Far::PatchTable::PatchHandle Handle;

/* Deep enough that semi-sharp creases up to sharpness 6 are resolved by
 * regular patches; what is left near extraordinary vertices goes to end
 * caps.  Gregory end caps are OpenSubdiv's recommended, most accurate
 * kind; B-spline end caps would make every patch polynomial (tighter
 * hulls) and passed the same seam tests here, but approximate the surface
 * near extraordinary vertices more coarsely, and bounds only need to be
 * conservative: a Gregory patch's basis is non-negative, so its 20 control
 * points bound it. */
static const int ISOLATION = 6;

namespace {
struct Vtx { /* a control point, in the shape PrimvarRefiner wants */
    double p[3];
    void Clear(void * = 0) { p[0] = p[1] = p[2] = 0; }
    void AddWithWeight(Vtx const &s, double w)
    {
        p[0] += w * s.p[0], p[1] += w * s.p[1], p[2] += w * s.p[2];
    }
};

/* A primitive variable's control values, in the shape PrimvarRefiner
 * wants: up to four components, unused ones left at zero. */
struct Val {
    double x[RY_OSD_PRIMVAR_MAX];
    void Clear(void * = 0)
    {
        for (double &c : x)
            c = 0;
    }
    void AddWithWeight(Val const &s, double w)
    {
        for (int c = 0; c < RY_OSD_PRIMVAR_MAX; c++)
            x[c] += w * s.x[c];
    }
};
} // namespace

struct ry_osd_primvar {
    int width;
    std::vector<Val> cv; /* indexed as ry_osd::cv: every refined level, then local points */
};

struct ry_osd {
    std::unique_ptr<Far::TopologyRefiner> refiner;
    std::unique_ptr<Far::PatchTable> table;
    std::unique_ptr<Far::PatchMap> map;
    std::vector<Vtx> cv;             /* refined vertices of every level, then local points */
    bool tri;                        /* Loop: Ptex faces are triangles */
    std::vector<int> first, face, sub;          /* base face -> ptex; ptex -> face, subface */
    std::vector<int> adjf, adje;                /* 4 per ptex face */
    std::vector<int> pstart;                    /* ptex -> its patches in phandle (CSR) */
    std::vector<Handle> phandle;
    double bez3[4][4], bezt4[15][15]; /* inverse Bernstein interpolation matrices */
};

/* --- validation and topology ------------------------------------------------------------ */

static int validate(const ry_osd_desc *d, ry_err *err)
{
    if (!d || d->npoints < 0 || d->nfaces <= 0 || !d->nverts || !d->verts ||
        (d->npoints > 0 && !d->P))
        return ry_errf(err, RY_EINVAL, "osd: mesh has no faces or missing arrays");
    if (d->scheme < RY_OSD_CATMARK || d->scheme > RY_OSD_BILINEAR || d->boundary < RY_OSD_BOUNDARY_NONE ||
        d->boundary > RY_OSD_BOUNDARY_EDGE_AND_CORNER)
        return ry_errf(err, RY_EINVAL, "osd: unknown scheme %d or boundary %d", d->scheme, d->boundary);
    for (long i = 0; i < 3L * d->npoints; i++)
        if (!std::isfinite(d->P[i]))
            return ry_errf(err, RY_EINVAL, "osd: point %ld is not finite", i / 3);
    for (int f = 0, k = 0; f < d->nfaces; k += d->nverts[f], f++) {
        int n = d->nverts[f];
        if (n < 3 || n > 65536)
            return ry_errf(err, RY_EINVAL, "osd: face %d has %d vertices (needs 3 to 65536)", f, n);
        if (d->scheme == RY_OSD_LOOP && n != 3)
            return ry_errf(err, RY_EINVAL, "osd: Loop needs triangles, face %d has %d vertices", f, n);
        for (int i = 0; i < n; i++) {
            int v = d->verts[k + i];
            if (v < 0 || v >= d->npoints)
                return ry_errf(err, RY_EINVAL, "osd: face %d vertex %d is %d, outside [0,%d)", f, i, v,
                               d->npoints);
        }
    }
    for (int c = 0, k = 0; c < d->ncreases; k += d->crease_nverts[c], c++) {
        if (d->crease_nverts[c] < 2)
            return ry_errf(err, RY_EINVAL, "osd: crease %d has %d vertices (needs 2)", c, d->crease_nverts[c]);
        if (!std::isfinite(d->crease_sharp[c]))
            return ry_errf(err, RY_EINVAL, "osd: crease %d sharpness is not finite", c);
        for (int i = 0; i < d->crease_nverts[c]; i++)
            if (d->crease_verts[k + i] < 0 || d->crease_verts[k + i] >= d->npoints)
                return ry_errf(err, RY_EINVAL, "osd: crease %d vertex %d out of range", c, d->crease_verts[k + i]);
    }
    for (int c = 0; c < d->ncorners; c++) {
        if (d->corner_verts[c] < 0 || d->corner_verts[c] >= d->npoints)
            return ry_errf(err, RY_EINVAL, "osd: corner %d vertex %d out of range", c, d->corner_verts[c]);
        if (!std::isfinite(d->corner_sharp[c]))
            return ry_errf(err, RY_EINVAL, "osd: corner %d sharpness is not finite", c);
    }
    for (int h = 0; h < d->nholes; h++)
        if (d->holes[h] < 0 || d->holes[h] >= d->nfaces)
            return ry_errf(err, RY_EINVAL, "osd: hole %d names face %d, outside [0,%d)", h, d->holes[h], d->nfaces);
    return 0;
}

namespace {
struct HalfEdge { long long key; int from, face, edge; };
}

/* For every base face edge: the face and edge across it, or -1 where the
 * edge is a boundary, non-manifold, or joins faces of opposite winding (no
 * Ptex rotation can express that).  Indexed like verts[]. */
static void base_neighbours(const ry_osd_desc *d, const std::vector<int> &fstart, std::vector<int> &nf,
                            std::vector<int> &ne)
{
    std::vector<HalfEdge> he;
    size_t nidx = (size_t)fstart[d->nfaces];
    he.reserve(nidx);
    for (int f = 0; f < d->nfaces; f++)
        for (int i = 0, n = d->nverts[f]; i < n; i++) {
            int a = d->verts[fstart[f] + i], b = d->verts[fstart[f] + (i + 1) % n];
            he.push_back({(long long)std::min(a, b) * d->npoints + std::max(a, b), a, f, i});
        }
    std::sort(he.begin(), he.end(), [](const HalfEdge &x, const HalfEdge &y) { return x.key < y.key; });
    nf.assign(nidx, -1);
    ne.assign(nidx, 0);
    for (size_t i = 0; i < he.size();) {
        size_t j = i;
        while (j < he.size() && he[j].key == he[i].key)
            j++;
        if (j - i == 2 && he[i].from != he[i + 1].from) {
            const HalfEdge &x = he[i], &y = he[i + 1];
            nf[fstart[x.face] + x.edge] = y.face, ne[fstart[x.face] + x.edge] = y.edge;
            nf[fstart[y.face] + y.edge] = x.face, ne[fstart[y.face] + y.edge] = x.edge;
        }
        i = j;
    }
}

/* Ptex adjacency, ptex-format.md §18.  A quad's edge facing an n-gon meets
 * the primary subface (the one whose edge 3 lies along it), which is the
 * n-gon's subface at the far end of its own edge. */
static void ptex_adjacency(ry_osd *o, const ry_osd_desc *d, const std::vector<int> &fstart)
{
    std::vector<int> nf, ne;
    base_neighbours(d, fstart, nf, ne);
    int np = (int)o->face.size();
    o->adjf.assign(4 * (size_t)np, -1);
    o->adje.assign(4 * (size_t)np, 0);
    auto nv = [&](int f) { return d->nverts[f]; };
    auto set = [&](int p, int e, int g, int j) {
        if (g >= 0)
            o->adjf[4 * p + e] = g, o->adje[4 * p + e] = j;
    };
    for (int f = 0; f < d->nfaces; f++) {
        int n = nv(f), p0 = o->first[f];
        const int *F = &nf[fstart[f]], *E = &ne[fstart[f]];
        if (o->tri || n == 4) {
            for (int e = 0; e < n; e++) {
                int g = F[e], j = E[e];
                if (g < 0)
                    continue;
                if (o->tri || nv(g) == 4)
                    set(p0, e, o->first[g], j);
                else
                    set(p0, e, o->first[g] + (j + 1) % nv(g), 3);
            }
            continue;
        }
        for (int i = 0; i < n; i++) {
            int p = p0 + i, im = (i + n - 1) % n;
            set(p, 1, p0 + (i + 1) % n, 2);
            set(p, 2, p0 + im, 1);
            if (F[i] >= 0) { /* edge 0: first half of polygon edge i, from v_i */
                int g = F[i], j = E[i];
                if (nv(g) == 4)
                    set(p, 0, o->first[g], j);
                else
                    set(p, 0, o->first[g] + (j + 1) % nv(g), 3);
            }
            if (F[im] >= 0) { /* edge 3: second half of polygon edge i-1, ending at v_i */
                int g = F[im], j = E[im];
                if (nv(g) == 4)
                    set(p, 3, o->first[g], j);
                else
                    set(p, 3, o->first[g] + j, 0);
            }
        }
    }
}

/* --- building ---------------------------------------------------------------------------- */

/* Inverse of the matrix M[k][i] = B_i(node k) of a Bernstein basis at
 * lattice nodes: applied to surface values at the nodes it gives the Bezier
 * net of a polynomial patch, whose convex hull bounds it. */
static void invert(int n, double *m, double *inv)
{
    for (int i = 0; i < n; i++)
        for (int j = 0; j < n; j++)
            inv[i * n + j] = i == j;
    for (int c = 0; c < n; c++) {
        int piv = c;
        for (int r = c + 1; r < n; r++)
            if (std::fabs(m[r * n + c]) > std::fabs(m[piv * n + c]))
                piv = r;
        for (int j = 0; j < n; j++)
            std::swap(m[c * n + j], m[piv * n + j]), std::swap(inv[c * n + j], inv[piv * n + j]);
        double s = 1 / m[c * n + c];
        for (int j = 0; j < n; j++)
            m[c * n + j] *= s, inv[c * n + j] *= s;
        for (int r = 0; r < n; r++)
            if (r != c) {
                double k = m[r * n + c];
                for (int j = 0; j < n; j++)
                    m[r * n + j] -= k * m[c * n + j], inv[r * n + j] -= k * inv[c * n + j];
            }
    }
}

static double binom(int n, int k) { return k < 0 || k > n ? 0 : n == 0 ? 1 : binom(n - 1, k - 1) + binom(n - 1, k); }

/* Lattice index of (i, j) in a degree-4 triangle: i + j <= 4, rows of j. */
static int tidx(int i, int j) { return j * 5 - j * (j - 1) / 2 + i; }

static void bezier_tables(ry_osd *o)
{
    double m3[16], mt[225];
    for (int k = 0; k < 4; k++)
        for (int i = 0; i < 4; i++)
            m3[k * 4 + i] = binom(3, i) * std::pow(k / 3.0, i) * std::pow(1 - k / 3.0, 3 - i);
    for (int kj = 0; kj <= 4; kj++)
        for (int ki = 0; ki + kj <= 4; ki++) {
            double s = ki / 4.0, t = kj / 4.0, w = 1 - s - t;
            for (int j = 0; j <= 4; j++)
                for (int i = 0; i + j <= 4; i++) {
                    int l = 4 - i - j;
                    double c = 24.0 / (std::tgamma(i + 1) * std::tgamma(j + 1) * std::tgamma(l + 1));
                    mt[tidx(ki, kj) * 15 + tidx(i, j)] = c * std::pow(s, i) * std::pow(t, j) * std::pow(w, l);
                }
        }
    invert(4, m3, &o->bez3[0][0]);
    invert(15, mt, &o->bezt4[0][0]);
}

static int build(const ry_osd_desc *d, ry_osd *o, ry_err *err)
{
    std::vector<int> fstart(d->nfaces + 1, 0);
    for (int f = 0; f < d->nfaces; f++)
        fstart[f + 1] = fstart[f] + d->nverts[f];

    /* Crease chains become vertex pairs; pairs that are not mesh edges are
     * dropped here (as RenderMan does) instead of making OpenSubdiv warn. */
    std::vector<int> pairs;
    std::vector<float> weights;
    std::vector<long long> edges;
    for (int f = 0; f < d->nfaces; f++)
        for (int i = 0, n = d->nverts[f]; i < n; i++) {
            long long a = d->verts[fstart[f] + i], b = d->verts[fstart[f] + (i + 1) % n];
            edges.push_back(std::min(a, b) * d->npoints + std::max(a, b));
        }
    std::sort(edges.begin(), edges.end());
    for (int c = 0, k = 0; c < d->ncreases; k += d->crease_nverts[c], c++)
        for (int i = 0; i + 1 < d->crease_nverts[c]; i++) {
            long long a = d->crease_verts[k + i], b = d->crease_verts[k + i + 1];
            if (std::binary_search(edges.begin(), edges.end(), std::min(a, b) * d->npoints + std::max(a, b))) {
                pairs.push_back((int)a), pairs.push_back((int)b);
                weights.push_back(d->crease_sharp[c]);
            }
        }

    Sdc::Options sdc;
    sdc.SetVtxBoundaryInterpolation(d->boundary == RY_OSD_BOUNDARY_NONE        ? Sdc::Options::VTX_BOUNDARY_NONE
                                    : d->boundary == RY_OSD_BOUNDARY_EDGE_ONLY ? Sdc::Options::VTX_BOUNDARY_EDGE_ONLY
                                                                               : Sdc::Options::VTX_BOUNDARY_EDGE_AND_CORNER);
    sdc.SetFVarLinearInterpolation(Sdc::Options::FVAR_LINEAR_ALL);
    Sdc::SchemeType type = d->scheme == RY_OSD_LOOP ? Sdc::SCHEME_LOOP
                           : d->scheme == RY_OSD_BILINEAR ? Sdc::SCHEME_BILINEAR : Sdc::SCHEME_CATMARK;
    Far::TopologyDescriptor td;
    td.numVertices = d->npoints;
    td.numFaces = d->nfaces;
    td.numVertsPerFace = d->nverts;
    td.vertIndicesPerFace = d->verts;
    td.numCreases = (int)weights.size();
    td.creaseVertexIndexPairs = pairs.data();
    td.creaseWeights = weights.data();
    td.numCorners = d->ncorners;
    td.cornerVertexIndices = d->corner_verts;
    td.cornerWeights = d->corner_sharp;
    td.numHoles = d->nholes;
    td.holeIndices = d->holes;
    o->refiner.reset(Far::TopologyRefinerFactory<Far::TopologyDescriptor>::Create(
        td, Far::TopologyRefinerFactory<Far::TopologyDescriptor>::Options(type, sdc)));
    if (!o->refiner)
        return ry_errf(err, RY_EINVAL, "osd: OpenSubdiv rejected the mesh topology");

    Far::PatchTableFactory::Options po(ISOLATION);
    po.SetEndCapType(Far::PatchTableFactory::Options::ENDCAP_GREGORY_BASIS);
    po.SetPatchPrecision<double>();
    po.useInfSharpPatch = true;                /* inf-sharp creases exactly, without isolating them */
    po.generateLegacySharpCornerPatches = false; /* on by default: makes smooth corners sharp */
    po.generateVaryingTables = false;
    o->refiner->RefineAdaptive(po.GetRefineAdaptiveOptions());
    o->table.reset(Far::PatchTableFactory::Create(*o->refiner, po));
    o->map.reset(new Far::PatchMap(*o->table));

    int nref = o->refiner->GetNumVerticesTotal(), nloc = o->table->GetNumLocalPoints();
    o->cv.resize((size_t)nref + nloc);
    for (int i = 0; i < d->npoints; i++)
        for (int c = 0; c < 3; c++)
            o->cv[i].p[c] = d->P[3 * i + c];
    Far::PrimvarRefinerReal<double> pr(*o->refiner);
    Vtx *src = o->cv.data();
    for (int l = 1; l <= o->refiner->GetMaxLevel(); l++) {
        Vtx *dst = src + o->refiner->GetLevel(l - 1).GetNumVertices();
        pr.Interpolate(l, src, dst);
        src = dst;
    }
    if (nloc)
        o->table->GetLocalPointStencilTable<double>()->UpdateValues(o->cv.data(), o->cv.data() + nref);

    Far::PtexIndices pi(*o->refiner);
    o->tri = type == Sdc::SCHEME_LOOP;
    int np = pi.GetNumFaces();
    o->first.resize(d->nfaces);
    o->face.assign(np, -1);
    o->sub.assign(np, -1);
    for (int f = 0; f < d->nfaces; f++) {
        int p0 = o->first[f] = pi.GetFaceId(f), n = d->nverts[f];
        int k = o->tri || n == 4 ? 1 : n;
        for (int i = 0; i < k; i++)
            if (p0 + i < np)
                o->face[p0 + i] = f, o->sub[p0 + i] = k == 1 ? -1 : i;
    }
    for (int p = 0; p < np; p++)
        if (o->face[p] < 0)
            return ry_errf(err, RY_EINTERNAL, "osd: Ptex face %d has no base face", p);
    ptex_adjacency(o, d, fstart);

    o->pstart.assign(np + 1, 0);
    for (int a = 0; a < o->table->GetNumPatchArrays(); a++)
        for (int i = 0; i < o->table->GetNumPatches(a); i++) {
            int p = o->table->GetPatchParam(a, i).GetFaceId();
            if (p < 0 || p >= np)
                return ry_errf(err, RY_EINTERNAL, "osd: patch names Ptex face %d of %d", p, np);
            o->pstart[p + 1]++;
        }
    for (int p = 0; p < np; p++)
        o->pstart[p + 1] += o->pstart[p];
    o->phandle.resize(o->pstart[np]);
    std::vector<int> fill(o->pstart.begin(), o->pstart.end() - 1);
    /* Handles as PatchMap makes them: patchIndex counts across arrays,
     * vertIndex is relative to the array's vertices. */
    for (int a = 0, cur = 0; a < o->table->GetNumPatchArrays(); a++) {
        int ncv = o->table->GetPatchArrayDescriptor(a).GetNumControlVertices();
        for (int i = 0; i < o->table->GetNumPatches(a); i++, cur++) {
            Handle h;
            h.arrayIndex = a, h.patchIndex = cur, h.vertIndex = i * ncv;
            o->phandle[fill[o->table->GetPatchParam(a, i).GetFaceId()]++] = h;
        }
    }
    bezier_tables(o);
    return 0;
}

/* --- evaluation -------------------------------------------------------------------------- */

/* Position and derivatives of one point of one patch, in the Ptex face's
 * own (u, v).  need: 0 position, 1 first, 2 second derivatives. */
static void eval_patch(const ry_osd *o, const Handle &h, double u, double v, int need, double out[6][3])
{
    double w[6][20];
    o->table->EvaluateBasis(h, u, v, w[0], need ? w[1] : 0, need ? w[2] : 0, need > 1 ? w[3] : 0,
                            need > 1 ? w[4] : 0, need > 1 ? w[5] : 0);
    Far::ConstIndexArray idx = o->table->GetPatchVertices(h);
    int nw = need == 0 ? 1 : need == 1 ? 3 : 6;
    for (int k = 0; k < nw; k++) {
        double s[3] = {0, 0, 0};
        for (int i = 0; i < idx.size(); i++) {
            const double *p = o->cv[idx[i]].p;
            s[0] += w[k][i] * p[0], s[1] += w[k][i] * p[1], s[2] += w[k][i] * p[2];
        }
        out[k][0] = s[0], out[k][1] = s[1], out[k][2] = s[2];
    }
    /* OpenSubdiv 3.5.0 scales derivatives by 2^depth even where the patch
     * descends from a non-quad face, whose subface starts at depth 1; and
     * on a rotated sub-triangle it negates the second derivatives along
     * with the first, though a double reflection leaves them unchanged. */
    Far::PatchParam pp = o->table->GetPatchParam(h);
    double s1 = pp.NonQuadRoot() ? 0.5 : 1, s2 = s1 * s1;
    if (o->tri && pp.IsTriangleRotated())
        s2 = -s2;
    for (int k = 1; k < nw; k++)
        for (int c = 0; c < 3; c++)
            out[k][c] *= k < 3 ? s1 : s2;
}

static bool ptex_ok(const ry_osd *o, int ptex)
{
    return o && ptex >= 0 && ptex < (int)o->face.size() && o->pstart[ptex + 1] > o->pstart[ptex];
}

static double clamp01(double x) { return x >= 0 ? (x <= 1 ? x : 1) : 0; /* also maps NaN to 0 */ }

/* u, v clamped to the face's domain: PatchMap asserts on anything outside. */
static void clamp_uv(const ry_osd *o, double &u, double &v)
{
    u = clamp01(u);
    v = clamp01(v);
    if (o->tri && u + v > 1) {
        double s = u + v;
        u /= s, v /= s;
    }
}

/* One point of a Ptex face, as ry_osd_eval gives it, into entry k of the
 * outputs (NULL ones skipped). */
static int eval_point(const ry_osd *o, int ptex, double u, double v, int need, size_t k, float *P, float *dPdu,
                      float *dPdv, float *d2)
{
    double r[6][3];
    clamp_uv(o, u, v);
    const Handle *h = o->map->FindPatch(ptex, u, v);
    if (!h)
        return RY_EINTERNAL;
    eval_patch(o, *h, u, v, need, r);
    for (int c = 0; c < 3; c++) {
        if (P)
            P[3 * k + c] = (float)r[0][c];
        if (dPdu)
            dPdu[3 * k + c] = (float)r[1][c];
        if (dPdv)
            dPdv[3 * k + c] = (float)r[2][c];
        if (d2)
            d2[9 * k + c] = (float)r[3][c], d2[9 * k + 3 + c] = (float)r[4][c], d2[9 * k + 6 + c] = (float)r[5][c];
    }
    return 0;
}

/* --- grids ----------------------------------------------------------------------------------- */

/* A regular patch is a tensor product of uniform cubic B-splines: with
 * (s, t) its local coordinates (PatchParam::Normalize of the face's u, v),
 * control point 4i + j has weight ws[j] * wt[i].  A boundary mask (no
 * control points beyond an edge: a mesh boundary, or an infinitely sharp
 * crease with useInfSharpPatch) stands for the reflection 2 P1 - P2 of the
 * missing row or column, which OpenSubdiv folds into the 16 weights
 * (boundBasisBSpline); it acts on the 1D weights of one direction alone,
 * bits 1 and 4 on rows (v low, v high), 2 and 8 on columns (u high, u low).
 * So over a grid inside one such patch the u weights are needed once per
 * column and the v weights once per row; each column reduces the 16
 * control points to 4 row points (for P and dPdv) and 4 more (for dPdu),
 * and each grid point is a 4-term sum.  It is the per-point arithmetic in
 * another order, in double: the two agree to rounding, a few 1e-16 of the
 * coordinates, before the conversion to float. */

/* Uniform cubic B-spline weights and derivatives at t, as OpenSubdiv's
 * evalBSplineCurve computes them; lo, hi: the first or last point is a
 * boundary reflection (adjustBSplineBoundaryWeights). */
static void bspline(double t, double w[4], double d[4], bool lo, bool hi)
{
    const double one6th = 1.0 / 6.0;
    double t2 = t * t, t3 = t * t2;
    w[0] = one6th * (1.0 - 3.0 * (t - t2) - t3);
    w[1] = one6th * (4.0 - 6.0 * t2 + 3.0 * t3);
    w[2] = one6th * (1.0 + 3.0 * (t + t2 - t3));
    w[3] = one6th * t3;
    d[0] = -0.5 * t2 + t - 0.5;
    d[1] = 1.5 * t2 - 2.0 * t;
    d[2] = -1.5 * t2 + t + 0.5;
    d[3] = 0.5 * t2;
    double *x[2] = {w, d};
    for (int k = 0; k < 2; k++) {
        if (lo)
            x[k][2] -= x[k][0], x[k][1] += 2.0 * x[k][0], x[k][0] = 0;
        if (hi)
            x[k][1] -= x[k][3], x[k][2] += 2.0 * x[k][3], x[k][3] = 0;
    }
}

/* The clamped range of n + 1 grid parameters. */
static void grid_span(const float *x, int n, double &lo, double &hi)
{
    lo = 1, hi = 0;
    for (int i = 0; i <= n; i++) {
        double c = clamp01(x[i]);
        lo = std::min(lo, c), hi = std::max(hi, c);
    }
}

/* The regular patch that PatchMap would find for every point of the
 * grid, or NULL when that is not one regular patch.  A patch's domain is
 * a dyadic square, half-open as PatchMap descends (u >= median goes up)
 * except that it is closed at 1; FindPatch at the low corner gives the
 * one patch that can hold the whole rectangle. */
static const Handle *grid_patch(const ry_osd *o, int ptex, int nu, int nv, const float *u, const float *v)
{
    if (o->tri)
        return NULL;
    double u0, u1, v0, v1;
    grid_span(u, nu, u0, u1);
    grid_span(v, nv, v0, v1);
    const Handle *h = o->map->FindPatch(ptex, u0, v0);
    if (!h)
        return NULL;
    Far::PatchDescriptor pd = o->table->GetPatchDescriptor(*h);
    if (pd.GetType() != Far::PatchDescriptor::REGULAR || pd.GetNumControlVertices() != 16)
        return NULL;
    Far::PatchParam pp = o->table->GetPatchParam(*h);
    double f = pp.GetParamFraction(), uhi = (pp.GetU() + 1) * f, vhi = (pp.GetV() + 1) * f;
    if (!(u1 < uhi || uhi == 1) || !(v1 < vhi || vhi == 1))
        return NULL;
    return h;
}

enum { GRID_COLS = 64 }; /* columns reduced at a time: 2 x 4 x 64 x 3 doubles of stack */

/* out[k] = w . rows[.][k] for k < n: one output row of a grid. */
static void grid_row(const double w[4], const double (*rows)[3 * GRID_COLS], int n, float *out)
{
    const double *r0 = rows[0], *r1 = rows[1], *r2 = rows[2], *r3 = rows[3];
    double w0 = w[0], w1 = w[1], w2 = w[2], w3 = w[3];
    int k = 0;
    for (; k + 4 <= n; k += 4) { /* unrolled so that -O2 vectorizes the block */
        double a = w0 * r0[k] + w1 * r1[k] + w2 * r2[k] + w3 * r3[k];
        double b = w0 * r0[k + 1] + w1 * r1[k + 1] + w2 * r2[k + 1] + w3 * r3[k + 1];
        double c = w0 * r0[k + 2] + w1 * r1[k + 2] + w2 * r2[k + 2] + w3 * r3[k + 2];
        double d = w0 * r0[k + 3] + w1 * r1[k + 3] + w2 * r2[k + 3] + w3 * r3[k + 3];
        out[k] = (float)a, out[k + 1] = (float)b, out[k + 2] = (float)c, out[k + 3] = (float)d;
    }
    for (; k < n; k++)
        out[k] = (float)(w0 * r0[k] + w1 * r1[k] + w2 * r2[k] + w3 * r3[k]);
}

/* The separable evaluation of a grid inside regular patch h.  A block of
 * columns is reduced to row points q (for P, dPdv) and d (for dPdu), laid
 * out as the outputs are (x y z per column), so each output row is one
 * contiguous 4-term sum. */
static void eval_grid_patch(const ry_osd *o, const Handle &h, int nu, int nv, const float *u, const float *v, float *P,
                            float *dPdu, float *dPdv)
{
    Far::PatchParam pp = o->table->GetPatchParam(h);
    Far::ConstIndexArray idx = o->table->GetPatchVertices(h);
    double cp[16][3];
    for (int k = 0; k < 16; k++)
        for (int c = 0; c < 3; c++)
            cp[k][c] = o->cv[idx[k]].p[c];
    /* Normalize's arithmetic; derivatives scaled as eval_patch scales them. */
    double inv = (double)(1.0f / pp.GetParamFraction()), su = pp.GetU(), sv = pp.GetV();
    double scale = (double)(1 << pp.GetDepth()) * (pp.NonQuadRoot() ? 0.5 : 1);
    int bnd = pp.GetBoundary();
    size_t row = (size_t)nu + 1;
    double q[4][3 * GRID_COLS], d[4][3 * GRID_COLS];
    for (int i0 = 0; i0 <= nu; i0 += GRID_COLS) {
        int nc = std::min((int)GRID_COLS, nu + 1 - i0);
        for (int i = 0; i < nc; i++) {
            double ws[4], ds[4];
            bspline(clamp01(u[i0 + i]) * inv - su, ws, ds, bnd & 8, bnd & 2);
            for (int k = 0; k < 4; k++)
                ds[k] *= scale;
            for (int r = 0; r < 4; r++)
                for (int c = 0; c < 3; c++) {
                    const double *p0 = cp[4 * r], *p1 = cp[4 * r + 1], *p2 = cp[4 * r + 2], *p3 = cp[4 * r + 3];
                    q[r][3 * i + c] = ws[0] * p0[c] + ws[1] * p1[c] + ws[2] * p2[c] + ws[3] * p3[c];
                    d[r][3 * i + c] = ds[0] * p0[c] + ds[1] * p1[c] + ds[2] * p2[c] + ds[3] * p3[c];
                }
        }
        for (int j = 0; j <= nv; j++) {
            double wt[4], dt[4];
            bspline(clamp01(v[j]) * inv - sv, wt, dt, bnd & 1, bnd & 4);
            for (int k = 0; k < 4; k++)
                dt[k] *= scale;
            size_t at = 3 * ((size_t)j * row + (size_t)i0);
            if (P)
                grid_row(wt, q, 3 * nc, P + at);
            if (dPdu)
                grid_row(wt, d, 3 * nc, dPdu + at);
            if (dPdv)
                grid_row(dt, q, 3 * nc, dPdv + at);
        }
    }
}

/* --- hull ---------------------------------------------------------------------------------- */

/* The triangle tri clipped by the rectangle lim = {u0, u1, v0, v1}
 * (Sutherland-Hodgman): a convex polygon of at most 7 corners in poly;
 * returns how many (fewer than 3: no area). */
static int clip_to_rect(const double tri[3][2], const double lim[4], double poly[8][2])
{
    int np = 3;
    memcpy(poly, tri, 3 * sizeof tri[0]);
    for (int side = 0; side < 4 && np >= 3; side++) {
        int axis = side / 2;
        double sg = side % 2 ? -1 : 1, c0 = lim[side];
        double out[8][2];
        int m = 0;
        for (int k = 0; k < np && m < 8; k++) {
            const double *a = poly[k], *b = poly[(k + 1) % np];
            double da = sg * (a[axis] - c0), db = sg * (b[axis] - c0);
            if (da >= 0) {
                out[m][0] = a[0];
                out[m++][1] = a[1];
            }
            if ((da >= 0) != (db >= 0) && m < 8) {
                double f = da / (da - db);
                out[m][0] = a[0] + f * (b[0] - a[0]);
                out[m++][1] = a[1] + f * (b[1] - a[1]);
            }
        }
        np = m;
        memcpy(poly, out, (size_t)m * sizeof out[0]);
    }
    return np;
}

/* Emits points for one patch over [u0,u1]x[v0,v1] (already clipped to the
 * patch's domain); returns how many. */
static int hull_patch(const ry_osd *o, const Handle &h, double u0, double u1, double v0, double v1,
                      float *pts, int at, int maxpts)
{
    Far::PatchDescriptor::Type t = o->table->GetPatchDescriptor(h).GetType();
    Far::PatchParam pp = o->table->GetPatchParam(h);
    double q[15][3], val[16][3], e[6][3];
    int n = 0;
    if (t == Far::PatchDescriptor::REGULAR || t == Far::PatchDescriptor::QUADS) {
        /* One polynomial over the patch: its Bezier net over the clipped
         * rectangle, from values at lattice nodes (this includes the
         * boundary-mask extrapolation OpenSubdiv applies to the weights). */
        static const double id2[4] = {1, 0, 0, 1}; /* a bilinear patch: its corners */
        int deg = t == Far::PatchDescriptor::REGULAR ? 3 : 1;
        const double *m = deg == 3 ? &o->bez3[0][0] : id2;
        if (deg == 3 && o->table->GetPatchVertices(h).size() == 16) {
            /* separably, as eval_grid_patch does: the u basis once per
             * column, the v basis once per row (a fifth of the work of
             * sixteen single points) */
            Far::ConstIndexArray idx = o->table->GetPatchVertices(h);
            double inv = (double)(1.0f / pp.GetParamFraction()), su = pp.GetU(), sv = pp.GetV();
            int bnd = pp.GetBoundary();
            double wu[4][4], wv[4][4], dummy[4], q[4][4][3];
            for (int i = 0; i < 4; i++) {
                bspline((u0 + (u1 - u0) * i / 3) * inv - su, wu[i], dummy, bnd & 8, bnd & 2);
                bspline((v0 + (v1 - v0) * i / 3) * inv - sv, wv[i], dummy, bnd & 1, bnd & 4);
            }
            for (int r = 0; r < 4; r++)
                for (int i = 0; i < 4; i++)
                    for (int c = 0; c < 3; c++) {
                        double a = 0;
                        for (int k = 0; k < 4; k++)
                            a += wu[i][k] * o->cv[idx[4 * r + k]].p[c];
                        q[r][i][c] = a;
                    }
            for (int j = 0; j < 4; j++)
                for (int i = 0; i < 4; i++)
                    for (int c = 0; c < 3; c++)
                        val[4 * j + i][c] = wv[j][0] * q[0][i][c] + wv[j][1] * q[1][i][c] +
                                            wv[j][2] * q[2][i][c] + wv[j][3] * q[3][i][c];
        } else {
            for (int j = 0; j <= deg; j++)
                for (int i = 0; i <= deg; i++) {
                    eval_patch(o, h, u0 + (u1 - u0) * i / deg, v0 + (v1 - v0) * j / deg, 0, e);
                    for (int c = 0; c < 3; c++)
                        val[j * (deg + 1) + i][c] = e[0][c];
                }
        }
        /* the net: m applied along u, then along v */
        int w = deg + 1;
        double tmp[16][3];
        for (int j = 0; j < w; j++)
            for (int b = 0; b < w; b++)
                for (int c = 0; c < 3; c++) {
                    double a = 0;
                    for (int i = 0; i < w; i++)
                        a += m[b * w + i] * val[j * w + i][c];
                    tmp[j * w + b][c] = a;
                }
        for (int a = 0; a < w; a++)
            for (int b = 0; b < w; b++, n++) {
                double s[3] = {0, 0, 0};
                for (int j = 0; j < w; j++)
                    for (int c = 0; c < 3; c++)
                        s[c] += m[a * w + j] * tmp[j * w + b][c];
                if (at + n < maxpts)
                    for (int c = 0; c < 3; c++)
                        pts[3 * (at + n) + c] = (float)s[c];
            }
        return n;
    }
    if (t == Far::PatchDescriptor::LOOP) {
        /* A quartic triangle.  The part of its domain inside the
         * rectangle (the triangle clipped by it, a convex polygon) is cut
         * into a fan of triangles, and each gets the Bezier net of the
         * quartic restricted to it, from its values at the triangle's
         * degree-4 lattice: the same polynomial, so its hull bounds that
         * part exactly, with no point outside the patch's domain.  The
         * whole domain gives the patch's own net. */
        double tri[3][2] = {{0, 0}, {1, 0}, {0, 1}}, poly[8][2];
        for (int k = 0; k < 3; k++)
            pp.UnnormalizeTriangle(tri[k][0], tri[k][1]);
        const double lim[4] = {u0, u1, v0, v1};
        int np = clip_to_rect(tri, lim, poly);
        if (np < 3) { /* touches only along a line or at a point: the whole net */
            np = 3;
            memcpy(poly, tri, sizeof tri);
        }
        for (int f = 1; f + 1 < np; f++) {
            const double *A = poly[0], *B = poly[f], *C = poly[f + 1];
            for (int j = 0; j <= 4; j++)
                for (int i = 0; i + j <= 4; i++) {
                    double s = i / 4.0, tt = j / 4.0, w = 1 - s - tt;
                    double u = w * A[0] + s * B[0] + tt * C[0], v = w * A[1] + s * B[1] + tt * C[1];
                    eval_patch(o, h, u, v, 0, e);
                    for (int c = 0; c < 3; c++)
                        q[tidx(i, j)][c] = e[0][c];
                }
            for (int r = 0; r < 15; r++, n++) {
                double acc[3] = {0, 0, 0};
                for (int k = 0; k < 15; k++)
                    for (int c = 0; c < 3; c++)
                        acc[c] += o->bezt4[r][k] * q[k][c];
                if (at + n < maxpts)
                    for (int c = 0; c < 3; c++)
                        pts[3 * (at + n) + c] = (float)acc[c];
            }
        }
        return n;
    }
    /* Gregory patches and linear triangles: their basis is non-negative
     * and sums to one, so the control points themselves bound the patch. */
    Far::ConstIndexArray idx = o->table->GetPatchVertices(h);
    for (int i = 0; i < idx.size(); i++, n++)
        if (at + n < maxpts)
            for (int c = 0; c < 3; c++)
                pts[3 * (at + n) + c] = (float)o->cv[idx[i]].p[c];
    return n;
}

/* --- the C API ------------------------------------------------------------------------------ */

extern "C" {

int ry_osd_new(const ry_osd_desc *desc, ry_osd **out, ry_err *err)
{
    *out = NULL;
    int rc = validate(desc, err);
    if (rc)
        return rc;
    ry_osd *o = NULL;
    try {
        o = new ry_osd();
        rc = build(desc, o, err);
    } catch (std::bad_alloc &) {
        rc = ry_errf(err, RY_ENOMEM, "osd: out of memory building the surface");
    } catch (...) {
        rc = ry_errf(err, RY_EINTERNAL, "osd: OpenSubdiv failed building the surface");
    }
    if (rc) {
        delete o;
        return rc;
    }
    *out = o;
    return 0;
}

void ry_osd_free(ry_osd *osd)
{
    try {
        delete osd;
    } catch (...) {
    }
}

int ry_osd_num_ptex(const ry_osd *osd) { return osd ? (int)osd->face.size() : 0; }
int ry_osd_is_triangle(const ry_osd *osd) { return osd && osd->tri; }

int ry_osd_first_ptex(const ry_osd *osd, int face)
{
    return osd && face >= 0 && face < (int)osd->first.size() ? osd->first[face] : -1;
}

void ry_osd_ptex_face(const ry_osd *osd, int ptex, int *face, int *subface)
{
    bool ok = osd && ptex >= 0 && ptex < (int)osd->face.size();
    if (face)
        *face = ok ? osd->face[ptex] : -1;
    if (subface)
        *subface = ok ? osd->sub[ptex] : -1;
}

int ry_osd_ptex_is_hole(const ry_osd *osd, int ptex) { return !ptex_ok(osd, ptex); }

void ry_osd_ptex_adjacency(const ry_osd *osd, int ptex, int adjfaces[4], int adjedges[4])
{
    for (int e = 0; e < 4; e++) {
        bool ok = osd && ptex >= 0 && ptex < (int)osd->face.size();
        adjfaces[e] = ok ? osd->adjf[4 * ptex + e] : -1;
        adjedges[e] = ok ? osd->adje[4 * ptex + e] : 0;
    }
}

int ry_osd_primvar_new(const ry_osd *osd, int width, const float *data, ry_osd_primvar **out,
                       ry_err *err)
{
    *out = NULL;
    if (!osd || width < 1 || width > RY_OSD_PRIMVAR_MAX || !data)
        return ry_errf(err, RY_EINVAL, "osd: a primitive variable of %d values a point", width);
    ry_osd_primvar *pv = NULL;
    try {
        pv = new ry_osd_primvar();
        pv->width = width;
        const Far::TopologyRefiner &r = *osd->refiner;
        int nbase = r.GetLevel(0).GetNumVertices();
        pv->cv.resize(osd->cv.size());
        for (int i = 0; i < nbase; i++) {
            pv->cv[i].Clear();
            for (int c = 0; c < width; c++)
                pv->cv[i].x[c] = data[(size_t)width * i + c];
        }
        /* the very refinement P went through (build), so the values follow
         * the surface's creases, corners and boundary rules */
        Far::PrimvarRefinerReal<double> pr(r);
        Val *src = pv->cv.data();
        for (int l = 1; l <= r.GetMaxLevel(); l++) {
            Val *dst = src + r.GetLevel(l - 1).GetNumVertices();
            pr.Interpolate(l, src, dst);
            src = dst;
        }
        int nref = r.GetNumVerticesTotal();
        if (osd->table->GetNumLocalPoints())
            osd->table->GetLocalPointStencilTable<double>()->UpdateValues(pv->cv.data(),
                                                                          pv->cv.data() + nref);
    } catch (std::bad_alloc &) {
        delete pv;
        return ry_errf(err, RY_ENOMEM, "osd: out of memory refining a primitive variable");
    } catch (...) {
        delete pv;
        return ry_errf(err, RY_EINTERNAL, "osd: OpenSubdiv failed refining a primitive variable");
    }
    *out = pv;
    return 0;
}

void ry_osd_primvar_free(ry_osd_primvar *pv)
{
    try {
        delete pv;
    } catch (...) {
    }
}

int ry_osd_primvar_eval(const ry_osd *osd, const ry_osd_primvar *pv, int ptex, int n,
                        const float *u, const float *v, float *out)
{
    if (!ptex_ok(osd, ptex) || !pv || n < 0)
        return RY_EINVAL;
    try {
        for (int i = 0; i < n; i++) {
            double uu = u[i], vv = v[i], w[20];
            clamp_uv(osd, uu, vv);
            const Handle *h = osd->map->FindPatch(ptex, uu, vv);
            if (!h)
                return RY_EINTERNAL;
            osd->table->EvaluateBasis(*h, uu, vv, w);
            Far::ConstIndexArray idx = osd->table->GetPatchVertices(*h);
            double s[RY_OSD_PRIMVAR_MAX] = {0, 0, 0, 0};
            for (int k = 0; k < idx.size(); k++)
                for (int c = 0; c < pv->width; c++)
                    s[c] += w[k] * pv->cv[idx[k]].x[c];
            for (int c = 0; c < pv->width; c++)
                out[(size_t)pv->width * i + c] = (float)s[c];
        }
        return 0;
    } catch (...) {
        return RY_EINTERNAL;
    }
}

int ry_osd_eval(const ry_osd *osd, int ptex, int n, const float *u, const float *v, float *P, float *dPdu,
                float *dPdv, float *d2)
{
    if (!ptex_ok(osd, ptex) || n < 0)
        return RY_EINVAL;
    try {
        int need = d2 ? 2 : dPdu || dPdv ? 1 : 0;
        for (int i = 0; i < n; i++) {
            int rc = eval_point(osd, ptex, u[i], v[i], need, (size_t)i, P, dPdu, dPdv, d2);
            if (rc)
                return rc;
        }
        return 0;
    } catch (...) {
        return RY_EINTERNAL;
    }
}

int ry_osd_eval_grid(const ry_osd *osd, int ptex, int nu, int nv, const float *u, const float *v, float *P,
                     float *dPdu, float *dPdv)
{
    if (!ptex_ok(osd, ptex) || nu < 0 || nv < 0 || nu == INT_MAX || nv == INT_MAX || !u || !v)
        return RY_EINVAL;
    try {
        if (!P && !dPdu && !dPdv)
            return 0;
        const Handle *h = grid_patch(osd, ptex, nu, nv, u, v);
        if (h) {
            eval_grid_patch(osd, *h, nu, nv, u, v, P, dPdu, dPdv);
            return 0;
        }
        int need = dPdu || dPdv ? 1 : 0;
        size_t row = (size_t)nu + 1;
        for (int j = 0; j <= nv; j++)
            for (int i = 0; i <= nu; i++) {
                int rc = eval_point(osd, ptex, u[i], v[j], need, (size_t)j * row + (size_t)i, P, dPdu, dPdv, NULL);
                if (rc)
                    return rc;
            }
        return 0;
    } catch (...) {
        return RY_EINTERNAL;
    }
}

int ry_osd_grid_is_separable(const ry_osd *osd, int ptex, int nu, int nv, const float *u, const float *v)
{
    if (!ptex_ok(osd, ptex) || nu < 0 || nv < 0 || nu == INT_MAX || nv == INT_MAX || !u || !v)
        return 0;
    try {
        return grid_patch(osd, ptex, nu, nv, u, v) != NULL;
    } catch (...) {
        return 0;
    }
}

int ry_osd_hull(const ry_osd *osd, int ptex, float u0, float u1, float v0, float v1, float *pts, int maxpts)
{
    if (!osd || ptex < 0 || ptex >= (int)osd->face.size() || !(u0 <= u1) || !(v0 <= v1))
        return RY_EINVAL;
    try {
        double a0 = std::max(0.0, (double)u0), a1 = std::min(1.0, (double)u1);
        double b0 = std::max(0.0, (double)v0), b1 = std::min(1.0, (double)v1);
        int total = 0;
        for (int k = osd->pstart[ptex]; k < osd->pstart[ptex + 1]; k++) {
            const Handle &h = osd->phandle[k];
            Far::PatchParam pp = osd->table->GetPatchParam(h);
            double lo[2] = {0, 0}, hi[2] = {1, 1};
            if (osd->tri) { /* bounding box of the (possibly rotated) sub-triangle */
                double c[3][2] = {{0, 0}, {1, 0}, {0, 1}};
                for (int i = 0; i < 3; i++)
                    pp.UnnormalizeTriangle(c[i][0], c[i][1]);
                for (int d = 0; d < 2; d++) {
                    lo[d] = std::min(c[0][d], std::min(c[1][d], c[2][d]));
                    hi[d] = std::max(c[0][d], std::max(c[1][d], c[2][d]));
                }
            } else {
                pp.Unnormalize(lo[0], lo[1]);
                pp.Unnormalize(hi[0], hi[1]);
            }
            double cu0 = std::max(a0, lo[0]), cu1 = std::min(a1, hi[0]);
            double cv0 = std::max(b0, lo[1]), cv1 = std::min(b1, hi[1]);
            /* Skip patches that only touch the rectangle along a line the
             * patch next to them covers too. */
            if (cu0 > cu1 || cv0 > cv1 || (cu0 == cu1 && a0 < a1) || (cv0 == cv1 && b0 < b1))
                continue;
            total += hull_patch(osd, h, cu0, cu1, cv0, cv1, pts, total, maxpts);
        }
        return total;
    } catch (...) {
        return RY_EINTERNAL;
    }
}

} /* extern "C" */
