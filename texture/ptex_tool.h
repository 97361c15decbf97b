/* ptex_tool.h: what the files of the `ptex` command share. */
#ifndef PTEX_TOOL_H
#define PTEX_TOOL_H

#include "ptex.h"

#define PTX_MAX_TOOL_CHANNELS 64

/* One line to stderr prefixed "ptex: ", then exit 1 (fail) or 2 (usage). */
void ptool_fail(const char *fmt, ...) __attribute__((format(printf, 1, 2), noreturn));
void ptool_usage(const char *fmt, ...) __attribute__((format(printf, 1, 2), noreturn));
ptx_cache *ptool_cache(int premult);
ptx_texture *ptool_open(ptx_cache *c, const char *path);
int ptool_int(const char *opt, const char *s, int lo, int hi);
/* The value after option argv[*i] (advancing *i), or a usage error saying
 * the option needs one. */
const char *ptool_value(int argc, char **argv, int *i);
#define ptool_to_float ptx_to_float

int ptool_eval(int argc, char **argv);
int ptool_compare(int argc, char **argv);
int ptool_bench(int argc, char **argv);

#endif
