/* ri.h: the RenderMan graphics state behind the RIB reader (internal).
 * SPDX-License-Identifier: Apache-2.0
 *
 * The RIB parser turns text into typed calls on this layer, the way pbrt's
 * parser drives a parser target: nothing here knows about tokens, and
 * nothing in the parser knows about stacks or scenes.  The layer keeps
 *   - the options (mutable until WorldBegin, saved at FrameBegin and
 *     restored at FrameEnd),
 *   - a stack of blocks (Frame, World, Attribute, Transform, Resource), each
 *     saving the attributes and the current transform (CTM),
 *   - Declare'd parameter types, Option "user" values, named coordinate
 *     systems and the lights of the current world,
 * and builds one ry_scene per world, handed to the frame callback at
 * WorldEnd.
 *
 * Transforms.  Before WorldBegin the CTM maps the current space to camera
 * space; the CTM at WorldBegin becomes opt.world_to_camera.  Inside the
 * world the CTM is reset to the identity and then maps the current space to
 * world space, so an object's object_to_world is simply the CTM at its
 * request, and Identity or Transform inside the world are relative to world
 * space (as in PRMan and pbrt).  Coordinate systems named before WorldBegin
 * are camera-relative and are turned into world space at WorldBegin.
 *
 * Ownership: file names passed in ryi_loc must stay valid for the read
 * (ryi_ri_intern keeps them); objects and parameter lists passed in are
 * moved (the layer frees them, also on error).  Single-threaded. */
#ifndef RY_RI_H
#define RY_RI_H

#include "err.h"
#include "log.h"
#include "rib.h"
#include "scene.h"

typedef struct ryi_loc {
    const char *file; /* interned by ryi_ri_intern */
    int line, col;
} ryi_loc;

typedef struct ryi_ri ryi_ri;

typedef enum {
    RYI_BLK_FRAME, RYI_BLK_WORLD, RYI_BLK_ATTR, RYI_BLK_XFORM, RYI_BLK_RESOURCE, RYI_BLK_OBJECT
} ryi_blk;

ryi_ri *ryi_ri_new(const ry_rib_opts *opts, ry_rib_frame_fn fn, void *ud, ry_log *log);
void ryi_ri_free(ryi_ri *ri);
ry_log *ryi_ri_log(ryi_ri *ri);
/* Keeps a copy of a file name for the whole read; NULL on OOM. */
const char *ryi_ri_intern(ryi_ri *ri, const char *file);

/* Blocks.  Begin pushes the state the block restores (`frame` is the
 * FrameBegin number, unused otherwise); End pops it and checks that it
 * closes the right kind of block.  FrameBegin also saves the options;
 * WorldBegin freezes them into a new scene; WorldEnd hands the scene to the
 * frame callback.  When the callback asks to stop, its value is kept and
 * returned by ryi_ri_stop (the callback's value is never confused with our
 * own error codes that way). */
int ryi_ri_begin(ryi_ri *ri, const ryi_loc *loc, ryi_blk kind, int frame, ry_err *err);
int ryi_ri_end(ryi_ri *ri, const ryi_loc *loc, ryi_blk kind, ry_err *err);
/* 0, or the non-zero value the frame callback returned to stop reading. */
int ryi_ri_stop(const ryi_ri *ri);
/* End of input: warns about blocks left open; an open world is an error. */
int ryi_ri_finish(ryi_ri *ri, const ryi_loc *loc, ry_err *err);

/* The options, or NULL inside a world (where they are frozen: the call
 * warns once per request name). */
ry_options *ryi_ri_options(ryi_ri *ri, const ryi_loc *loc, const char *request);
ry_attrs *ryi_ri_attrs(ryi_ri *ri);
int ryi_ri_in_world(const ryi_ri *ri);
int ryi_ri_depth(const ryi_ri *ri); /* blocks open */
const ry_mat4 *ryi_ri_ctm(const ryi_ri *ri); /* the current transform: to world (to camera before WorldBegin) */
/* Option "searchpath" "archive" as it stands (NULL if unset). */
const char *ryi_ri_archive_path(const ryi_ri *ri);
int ryi_ri_frame(const ryi_ri *ri);

/* Transforms, in RenderMan order: m is applied to points before the CTM. */
void ryi_ri_concat(ryi_ri *ri, const ry_mat4 *m);
void ryi_ri_set_transform(ryi_ri *ri, const ry_mat4 *m);
void ryi_ri_identity(ryi_ri *ri);
/* Projection resets the CTM to camera space (RI spec). */
void ryi_ri_projection_reset(ryi_ri *ri);
int ryi_ri_coordsys(ryi_ri *ri, const ryi_loc *loc, const char *name, int scoped, ry_err *err);
int ryi_ri_coordsys_transform(ryi_ri *ri, const ryi_loc *loc, const char *name, ry_err *err);

/* Declare'd types; returns 1 and *out when name was declared. */
int ryi_ri_declare(ryi_ri *ri, const char *name, const ry_pdecl *d, ry_err *err);
int ryi_ri_find_decl(const ryi_ri *ri, const char *name, ry_pdecl *out);

/* Option "user" values (kept for IfBegin expressions). */
int ryi_ri_user_option(ryi_ri *ri, const ry_param *p, ry_err *err);
/* $user:name lookup: the attribute first, then the option; NULL if absent. */
const ry_param *ryi_ri_user(const ryi_ri *ri, const char *name);

/* LightSource: handle is the integer handle, or handle_name a string one.
 * Outside a world the light is ignored with a warning.  Takes params. */
int ryi_ri_light(ryi_ri *ri, const ryi_loc *loc, const char *shader, int handle,
                 const char *handle_name, ry_paramlist *params, ry_err *err);
int ryi_ri_illuminate(ryi_ri *ri, const ryi_loc *loc, int handle, const char *handle_name, int on,
                      ry_err *err);

/* Object instancing (RI 3.2, 4.4).  ObjectBegin opens a block (saving
 * attributes and CTM, as AttributeBegin does) with the CTM reset to the
 * identity; until its ObjectEnd (ryi_ri_end with RYI_BLK_OBJECT) the
 * geometry is recorded, with its transform relative to the block, under
 * name (a number's text or a string; a name defined again is replaced).
 * ObjectInstance adds a copy of each recorded object with the attributes
 * current at the instance and its transform followed by the CTM.
 * Definitions last for the whole read.  An unknown name is a warning. */
int ryi_ri_object_begin(ryi_ri *ri, const ryi_loc *loc, const char *name, ry_err *err);
int ryi_ri_object_instance(ryi_ri *ri, const ryi_loc *loc, const char *name, ry_err *err);
/* 1 (and its ObjectBegin's place, when loc is not NULL) while a definition
 * is being recorded. */
int ryi_ri_object_open(const ryi_ri *ri, ryi_loc *loc);

/* 1 when geometry is kept: inside a world of a frame the caller wants, or
 * inside an object definition. */
int ryi_ri_wants_geometry(ryi_ri *ri, const ryi_loc *loc, const char *request);
/* Adds an object (kind and u filled in; moved in) with the current
 * attributes and CTM. */
int ryi_ri_add_object(ryi_ri *ri, const ryi_loc *loc, ry_object *obj, ry_err *err);

/* Deep copy of options (paths, displays); 0 or -1 on OOM. */
int ryi_options_copy(ry_options *dst, const ry_options *src);

#endif
