/* scene.h: the frozen description of one frame, as the scene readers build it.
 *
 * A ry_scene is everything between WorldBegin and WorldEnd plus the options
 * in force at WorldBegin.  It is built by the RIB reader (or by tests
 * directly), never changed once rendering starts, and knows nothing of
 * dicing.  Every object carries a copy of the attributes it was declared
 * with; shader and light references are by name plus parameters and are
 * resolved by the renderer.  All memory belongs to the scene and goes with
 * ry_scene_free. */
#ifndef RY_SCENE_H
#define RY_SCENE_H

#include <stddef.h>

#include "mathx.h"
#include "param.h"

/* Where a request came from, for messages. */
typedef struct ry_srcloc {
    const char *file; /* owned by the scene's string pool (ry_scene.files) */
    int line;
} ry_srcloc;

typedef struct ry_shader_ref {
    char *name;          /* NULL: none bound */
    ry_paramlist params; /* as given in the request, types resolved */
    ry_srcloc loc;
    /* "shader" space: the current transform at the request (to world);
     * has_space 0 for a binding made without one (then the object's) */
    ry_mat4 shader_to_world;
    int has_space;
} ry_shader_ref;

typedef enum { RY_PROJ_PERSPECTIVE, RY_PROJ_ORTHOGRAPHIC } ry_projection;
typedef enum { RY_INTERP_CONSTANT, RY_INTERP_SMOOTH } ry_shading_interp;
typedef enum { RY_DEPTH_MIN, RY_DEPTH_MAX, RY_DEPTH_AVERAGE, RY_DEPTH_MIDPOINT } ry_depthfilter;

typedef struct ry_quantize {
    float one, min, max, dither; /* RIB Quantize; one == 0 means float output */
} ry_quantize;

typedef struct ry_display {
    char *name;          /* file name */
    char *type;          /* "file", "tiff", "openexr", "png", "framebuffer", ... */
    char *mode;          /* "rgba", "rgb", "z", "N", "faceid", an AOV name, ... */
    ry_paramlist params; /* display parameters (e.g. "quantize", "string compression") */
    ry_srcloc loc;
} ry_display;

#define RY_MAX_EYESPLITS 32

/* Options: fixed once WorldBegin is reached. */
typedef struct ry_options {
    int xres, yres;
    float pixel_aspect;
    float frame_aspect;      /* FrameAspectRatio; 0 = not given (xres * pixel_aspect / yres) */
    int screen_set;          /* ScreenWindow given; else derived from the format */
    float screen[4];         /* left right bottom top */
    float crop[4];           /* xmin xmax ymin ymax, in [0,1]; default 0 1 0 1 */
    ry_projection projection;
    float fov;               /* degrees, perspective only; default 90 */
    float near_clip, far_clip;
    int xsamples, ysamples;  /* PixelSamples, rounded up to >= 1 */
    char pixel_filter[32];   /* "gaussian", "box", "triangle", "catmull-rom", ... */
    float filter_width[2];
    float exposure_gain, exposure_gamma;
    ry_quantize quant_color, quant_depth;
    char hider[32];          /* "hidden" */
    int jitter;              /* Hider "jitter"; default 1 */
    ry_depthfilter depthfilter;
    float othreshold[3];     /* Option "limits" "othreshold", default 0.996 */
    int bucket_w, bucket_h;  /* Option "limits" "bucketsize", default 16 16 */
    int gridsize;            /* Option "limits" "gridsize", default 256 */
    int eyesplits;           /* Option "limits" "eyesplits", default 16, at most RY_MAX_EYESPLITS */
    size_t texture_memory;   /* Option "limits" "texturememory" in bytes (RIB gives KiB) */
    char *shader_path;       /* Option "searchpath" "shader", ':'-separated, may be NULL */
    char *texture_path;      /* Option "searchpath" "texture" */
    char *archive_path;      /* Option "searchpath" "archive" */
    int has_background;      /* Imager "background" */
    float background[3];
    int frame;               /* FrameBegin number; 0 outside frames */
    ry_mat4 world_to_camera; /* the transform in force at WorldBegin */
    ry_display *displays;    /* first is the primary; others came with '+' */
    int ndisplays;
} ry_options;

typedef struct ry_attrs {
    float color[3];      /* Color, default 1 1 1 */
    float opacity[3];    /* Opacity, default 1 1 1 */
    float shading_rate;  /* ShadingRate, default 1 */
    int sides;           /* Sides, 1 or 2, default 2 */
    int matte;           /* Matte */
    int camera_hidden;   /* Attribute "visibility" "camera" 0: not rendered */
    int reverse_orientation; /* Orientation "inside"/ReverseOrientation parity */
    ry_shading_interp interp;
    float displacement_bound;     /* Attribute "displacementbound" "sphere" */
    char *displacement_bound_space; /* its "coordinatesystem", NULL = object */
    ry_shader_ref surface;
    ry_shader_ref displacement;
    int *lights;         /* indices into ry_scene.lights that illuminate this object */
    int nlights;
    char *name;          /* Attribute "identifier" "name", may be NULL */
    ry_paramlist user;   /* Attribute "user" and other attributes kept for shaders */
    ry_mat4 object_to_world;
} ry_attrs;

typedef enum { RY_SCHEME_CATMARK, RY_SCHEME_LOOP, RY_SCHEME_BILINEAR } ry_scheme;
typedef enum { RY_BOUNDARY_NONE, RY_BOUNDARY_EDGE_ONLY, RY_BOUNDARY_EDGE_AND_CORNER } ry_boundary;

/* A face-vertex mesh: SubdivisionMesh, PointsPolygons, Polygon,
 * GeneralPolygon, PointsGeneralPolygons (a polygon with holes arrives cut
 * into triangles, polytri.c) and OBJ files.  Indices are validated by the
 * reader: every vertex index is in [0, npoints), every face has >= 3
 * vertices. */
typedef struct ry_mesh {
    ry_scheme scheme;        /* polygons are RY_SCHEME_BILINEAR */
    int nfaces;
    int *nverts;             /* [nfaces] */
    int nindices;
    int *verts;              /* [nindices] */
    int npoints;
    float *P;                /* [3 * npoints], object space */
    ry_boundary boundary;    /* "interpolateboundary": 0 none, 1 edge and corner (RIB), 2 edge only */
    int fvar_boundary;       /* "facevaryinginterpolateboundary" value, kept for completeness */
    int ncreases;            /* each crease is a chain of vertices with one sharpness */
    int *crease_nverts;      /* [ncreases] */
    int *crease_verts;       /* concatenated chains */
    float *crease_sharp;     /* [ncreases] */
    int ncorners;
    int *corner_verts;
    float *corner_sharp;
    int nholes;
    int *holes;              /* face indices */
    int faceindex_base;      /* "__faceindex" or declared "faceid" constant: offset added to Ptex ids */
    ry_paramlist prims;      /* all primitive variables other than P */
} ry_mesh;

/* A quadric's primitive variables hold what their class asks for on a
 * surface with one face and four corners: constant and uniform 1 value,
 * varying, vertex, facevarying and facevertex 4, at (u, v) = (0, 0),
 * (1, 0), (0, 1), (1, 1) in that order (the RenderMan specification's). */
typedef struct ry_sphere {
    float radius, zmin, zmax, thetamax; /* degrees */
    ry_paramlist prims;
} ry_sphere;

/* The other quadrics of the RenderMan specification, each swept through
 * thetamax degrees about z; p[] holds the request's numbers in order:
 *   Cylinder radius zmin zmax; Cone height radius; Disk height radius;
 *   Paraboloid rmax zmin zmax; Hyperboloid x1 y1 z1 x2 y2 z2;
 *   Torus rmajor rminor phimin phimax (degrees). */
typedef enum {
    RY_Q_CYLINDER, RY_Q_CONE, RY_Q_DISK, RY_Q_PARABOLOID, RY_Q_HYPERBOLOID, RY_Q_TORUS
} ry_quadric_kind;

typedef struct ry_quadric {
    ry_quadric_kind kind;
    float p[6];
    float thetamax; /* degrees */
    ry_paramlist prims;      /* as a sphere's */
} ry_quadric;

typedef enum { RY_GEOM_MESH, RY_GEOM_SPHERE, RY_GEOM_QUADRIC } ry_geom_kind;

typedef struct ry_object {
    ry_geom_kind kind;
    ry_attrs attrs;
    ry_srcloc loc;
    union {
        ry_mesh mesh;
        ry_sphere sphere;
        ry_quadric quadric;
    } u;
} ry_object;

typedef struct ry_light {
    ry_shader_ref shader;
    ry_mat4 light_to_world;   /* the transform at LightSource */
    int handle;               /* sequence number or the handle given */
    char *handle_name;        /* string handles (RIB 3.3+), may be NULL */
    int on;                   /* Illuminate state at WorldEnd (for objects declared later) */
} ry_light;

typedef struct ry_coordsys {
    char *name;
    ry_mat4 to_world;
} ry_coordsys;

typedef struct ry_scene {
    ry_options opt;
    ry_light *lights;
    int nlights;
    ry_object *objects;
    int nobjects;
    ry_coordsys *coordsys;
    int ncoordsys;
    char **files;            /* string pool for ry_srcloc.file */
    int nfiles;
} ry_scene;

/* Defaults as the RenderMan specification gives them (640x480, 2x2
 * samples, gaussian 2x2, perspective... see scene.c). */
void ry_options_default(ry_options *o);
void ry_attrs_default(ry_attrs *a);
/* Deep copies and frees; copy returns 0 or -1 on OOM. */
int ry_attrs_copy(ry_attrs *dst, const ry_attrs *src);
void ry_attrs_free(ry_attrs *a);
void ry_options_free(ry_options *o);
void ry_mesh_free(ry_mesh *m);
/* A deep copy of src into dst; 0, or -1 on OOM with dst left empty. */
int ry_mesh_copy(ry_mesh *dst, const ry_mesh *src);
/* The crease steps of m (consecutive vertices of a chain) that are no
 * edge of any face, which OpenSubdiv ignores: how many, and the first
 * (its chain and vertices); -1 when out of memory. */
int ry_mesh_crease_gaps(const ry_mesh *m, int *chain, int *va, int *vb);
/* The geometry of an object of any kind (o->u), freed or deep-copied in
 * the same way; attributes are not touched. */
void ry_geom_free(ry_object *o);
int ry_geom_copy(ry_object *dst, const ry_object *src);
/* An object's primitive variables other than P. */
const ry_paramlist *ry_object_prims(const ry_object *o);
void ry_shader_ref_free(ry_shader_ref *r);
int ry_shader_ref_copy(ry_shader_ref *dst, const ry_shader_ref *src);

ry_scene *ry_scene_new(void);
void ry_scene_free(ry_scene *s);
/* Interns a file name in the scene's pool; returns the pooled pointer or NULL. */
const char *ry_scene_intern_file(ry_scene *s, const char *file);
/* Appends an object (moved in: the scene takes ownership of its contents). */
int ry_scene_add_object(ry_scene *s, ry_object *obj);
/* Looks up a named coordinate system; returns NULL if absent. */
const ry_coordsys *ry_scene_coordsys(const ry_scene *s, const char *name);

#endif
