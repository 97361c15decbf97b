/* json.h: a small JSON DOM for tests (reference data such as
 * ../shared/ptex-reference/NAME.info.json).
 *
 * json_parse builds a tree that the caller frees with json_free.  Numbers
 * are doubles; NaN, Infinity and -Infinity (as Python writes them) are
 * accepted as well.  Strings are UTF-8, NUL-terminated (an escaped \u0000
 * shortens them; len keeps the full length).  Objects keep their keys in
 * file order; with duplicate keys json_get finds the last, as most readers
 * do.  Lookups take NULL and wrong types and return NULL or the default, so
 * chains like json_num(json_get(json_at(faces, 3), "ulog2"), -1) need no
 * checks in between. */
#ifndef JSON_H
#define JSON_H

#include <stddef.h>

typedef enum { JSON_NULL, JSON_FALSE, JSON_TRUE, JSON_NUMBER, JSON_STRING, JSON_ARRAY, JSON_OBJECT } json_type;

typedef struct json_value json_value;
struct json_value {
    json_type type;
    double num;          /* JSON_NUMBER */
    char *str;           /* JSON_STRING */
    size_t len;          /* JSON_STRING: bytes, without the terminating NUL */
    int n;               /* JSON_ARRAY / JSON_OBJECT: element count */
    json_value *items;   /* [n] elements or member values */
    char **keys;         /* JSON_OBJECT: [n] member names */
};

/* Parses text[0..len); returns NULL with a message ("line L col C: ...") in
 * err[errlen] on malformed input, excess nesting (> 1000) or no memory. */
json_value *json_parse(const char *text, size_t len, char *err, size_t errlen);
/* Reads and parses a file. */
json_value *json_parse_file(const char *path, char *err, size_t errlen);
void json_free(json_value *v);

/* Member of an object (last one with that key), or NULL. */
const json_value *json_get(const json_value *obj, const char *key);
/* Element i of an array, or NULL when out of range. */
const json_value *json_at(const json_value *arr, int i);
/* Elements of an array or members of an object; 0 for anything else. */
int json_len(const json_value *v);
/* The number, or def if v is not a number. */
double json_num(const json_value *v, double def);
/* The string, or NULL if v is not a string. */
const char *json_str(const json_value *v);
/* 1 for true, 0 for false, def otherwise. */
int json_bool(const json_value *v, int def);

#endif
