/* bake.h: `reyes bake`, procedural Ptex textures for meshes.
 *
 * Scenes get their textures at build time from this command instead of
 * binary files in the repository.  The faces, their numbering, the subface
 * flags and the adjacency come from the OpenSubdiv shim, so a baked file
 * fits the renderer's Ptex faces exactly; see bake.c for the patterns. */
#ifndef RY_BAKE_H
#define RY_BAKE_H

/* The command: argv holds the arguments after "bake".  Returns the exit
 * status: 0 written, 1 an error (reported on stderr), 2 bad usage. */
int ry_bake_main(int argc, char **argv);

#endif
