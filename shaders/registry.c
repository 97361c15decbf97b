/* registry.c: shader classes by name: built-ins, and user shaders loaded
 * from shared objects on the shader search path.
 *
 * A ry_shader_lib belongs to one run.  Loaded libraries stay open until it
 * is freed (their classes are referenced by bindings of every frame); a
 * name that was looked for and not found is remembered too, so a missing
 * shader costs one search per run.  A mutex guards the list: lookups happen
 * while binding, not per grid. */
#include <dlfcn.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "builtin.h"
#include "shade.h"

static const ry_shader_class *const builtins[] = {
    &ry_sh_constant, &ry_sh_matte, &ry_sh_plastic, &ry_sh_metal, &ry_sh_defaultsurface,
    &ry_sh_ambientlight, &ry_sh_distantlight, &ry_sh_pointlight, &ry_sh_spotlight,
    &ry_sh_sinedisp,
    &ry_sh_ptexcolor, &ry_sh_ptexdisp,
    &ry_sh_showfaces, &ry_sh_showuv, &ry_sh_showtexels, &ry_sh_showlevel,
};

const ry_shader_class *ry_shader_builtin(const char *name)
{
    for (size_t k = 0; k < sizeof builtins / sizeof *builtins; k++)
        if (strcmp(builtins[k]->name, name) == 0)
            return builtins[k];
    return NULL;
}

typedef struct loaded {
    char *name;
    char *path_searched; /* the search path it was looked up with */
    void *handle;        /* NULL: not found on that path */
    const ry_shader_class *cls;
} loaded;

struct ry_shader_lib {
    pthread_mutex_t mu;
    ry_log *log;
    loaded *items;
    int n;
};

ry_shader_lib *ry_shader_lib_new(ry_log *log)
{
    ry_shader_lib *lib = calloc(1, sizeof *lib);
    if (!lib)
        return NULL;
    pthread_mutex_init(&lib->mu, NULL);
    lib->log = log;
    return lib;
}

void ry_shader_lib_free(ry_shader_lib *lib)
{
    if (!lib)
        return;
    for (int k = 0; k < lib->n; k++) {
        if (lib->items[k].handle)
            dlclose(lib->items[k].handle);
        free(lib->items[k].name);
        free(lib->items[k].path_searched);
    }
    free(lib->items);
    pthread_mutex_destroy(&lib->mu);
    free(lib);
}

/* Tries dir/name.so; returns the class or NULL (with the reason logged when
 * the file exists but is not a usable shader). */
static const ry_shader_class *try_load(ry_shader_lib *lib, const char *dir, size_t dlen,
                                       const char *name, void **handle)
{
    char path[4096];
    if (dlen == 0)
        snprintf(path, sizeof path, "./%s.so", name);
    else
        snprintf(path, sizeof path, "%.*s/%s.so", (int)dlen, dir, name);
    FILE *f = fopen(path, "rb");
    if (!f)
        return NULL;
    fclose(f);
    void *h = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!h) {
        ry_log_warn(lib->log, path, 0, 0, "cannot load shader: %s", dlerror());
        return NULL;
    }
    const ry_shader_class *cls = dlsym(h, "ry_shader");
    if (!cls) {
        ry_log_warn(lib->log, path, 0, 0, "not a shader: it exports no \"ry_shader\" class");
    } else if (cls->abi != RY_SHADER_ABI) {
        ry_log_warn(lib->log, path, 0, 0, "shader built for interface version %d, this renderer "
                    "has %d; rebuild it", cls->abi, RY_SHADER_ABI);
        cls = NULL;
    } else if (!cls->name || strcmp(cls->name, name) != 0 || !cls->shade) {
        ry_log_warn(lib->log, path, 0, 0, "shader class is named \"%s\", not \"%s\"",
                    cls->name ? cls->name : "(null)", name);
        cls = NULL;
    }
    if (!cls) {
        dlclose(h);
        return NULL;
    }
    ry_log_verbose(lib->log, "shader \"%s\": loaded %s", name, path);
    *handle = h;
    return cls;
}

const ry_shader_class *ry_shader_lib_find(ry_shader_lib *lib, const char *name, const char *path)
{
    if (!name || !*name || strchr(name, '/'))
        return NULL;
    const char *p = path ? path : "";
    pthread_mutex_lock(&lib->mu);
    for (int k = 0; k < lib->n; k++)
        if (!strcmp(lib->items[k].name, name) && !strcmp(lib->items[k].path_searched, p)) {
            const ry_shader_class *cls = lib->items[k].cls;
            pthread_mutex_unlock(&lib->mu);
            return cls ? cls : ry_shader_builtin(name);
        }
    void *handle = NULL;
    const ry_shader_class *cls = NULL;
    for (const char *d = p; *p && !cls;) {
        const char *e = strchr(d, ':');
        size_t len = e ? (size_t)(e - d) : strlen(d);
        cls = try_load(lib, d, len, name, &handle);
        if (!e)
            break;
        d = e + 1;
    }
    loaded *ni = realloc(lib->items, (size_t)(lib->n + 1) * sizeof *ni);
    if (ni) {
        lib->items = ni;
        ni[lib->n].name = strdup(name);
        ni[lib->n].path_searched = strdup(p);
        ni[lib->n].handle = handle;
        ni[lib->n].cls = cls;
        if (ni[lib->n].name && ni[lib->n].path_searched)
            lib->n++;
        else {
            free(ni[lib->n].name);
            free(ni[lib->n].path_searched);
        }
    }
    pthread_mutex_unlock(&lib->mu);
    return cls ? cls : ry_shader_builtin(name);
}
