/* t_json.c: the test-only JSON reader, on hand-made text and on every
 * reference info.json. */
#include <criterion/criterion.h>
#include <dirent.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "json.h"
#include "testutil.h"

static json_value *parse(const char *s, char *err)
{
    return json_parse(s, strlen(s), err, 256);
}

Test(json, values_and_lookups)
{
    char err[256] = "";
    json_value *v = parse(" {\"a\": [1, -2.5e3, 0, true, false, null, \"x\\n\\u00e9\\ud83d\\ude00\"],"
                          " \"b\": {\"c\": {}}, \"d\": [], \"a2\": NaN, \"e\": -Infinity, \"a\": 7}\n",
                          err);
    cr_assert_not_null(v, "%s", err);
    cr_assert_eq(json_len(v), 6);
    cr_assert_eq(json_num(json_get(v, "a"), 0), 7, "the last duplicate wins");
    const json_value *a = &v->items[0];
    cr_assert_eq(json_len(a), 7);
    cr_assert_eq(json_num(json_at(a, 0), 0), 1);
    cr_assert_eq(json_num(json_at(a, 1), 0), -2500);
    cr_assert_eq(json_bool(json_at(a, 3), -1), 1);
    cr_assert_eq(json_bool(json_at(a, 4), -1), 0);
    cr_assert_not_null(json_at(a, 5));
    cr_assert_eq(json_at(a, 5)->type, JSON_NULL);
    cr_assert_str_eq(json_str(json_at(a, 6)), "x\n\xc3\xa9\xf0\x9f\x98\x80");
    cr_assert_null(json_at(a, 7));
    cr_assert_null(json_at(a, -1));
    cr_assert_eq(json_len(json_get(json_get(v, "b"), "c")), 0);
    cr_assert_not_null(json_get(json_get(v, "b"), "c"));
    cr_assert_eq(json_get(json_get(v, "b"), "c")->type, JSON_OBJECT);
    cr_assert_not_null(json_get(v, "d"));
    cr_assert_eq(json_get(v, "d")->type, JSON_ARRAY);
    cr_assert(isnan(json_num(json_get(v, "a2"), 0)));
    cr_assert(isinf(json_num(json_get(v, "e"), 0)) && json_num(json_get(v, "e"), 0) < 0);
    cr_assert_null(json_get(v, "zz"));
    cr_assert_eq(json_num(json_get(v, "zz"), -3), -3, "defaults pass through missing members");
    cr_assert_null(json_str(json_get(v, "b")));
    json_free(v);
}

Test(json, malformed_input_is_refused_with_a_position)
{
    const char *bad[] = {"", "{", "[1,]", "{\"a\" 1}", "{\"a\":1,}", "[01]", "[1.]", "[.5]", "[1e]", "\"abc",
                         "\"a\\q\"", "\"\\ud800\\u0041\"", "[1] 2", "tru", "{1:2}", "[\"a\tb\"]", "-", "[--1]"};
    for (size_t i = 0; i < sizeof bad / sizeof *bad; i++) {
        char err[256] = "";
        json_value *v = parse(bad[i], err);
        cr_assert_null(v, "accepted '%s'", bad[i]);
        cr_assert(strstr(err, "line 1 col"), "'%s': message '%s'", bad[i], err);
        json_free(v);
    }
    char err[256];
    cr_assert_null(json_parse("[1,\n\n  x]", 9, err, sizeof err));
    cr_assert(strstr(err, "line 3 col 3"), "%s", err);
}

Test(json, deep_nesting_is_refused_not_a_crash)
{
    static char deep[200001];
    memset(deep, '[', 200000);
    char err[256];
    cr_assert_null(json_parse(deep, 200000, err, sizeof err));
    cr_assert(strstr(err, "nesting"), "%s", err);
}

Test(json, every_reference_info_file_parses)
{
    DIR *d = opendir(tu_shared("ptex-reference"));
    cr_assert_not_null(d);
    int n = 0;
    for (struct dirent *de; (de = readdir(d));) {
        size_t l = strlen(de->d_name);
        if (l < 10 || strcmp(de->d_name + l - 10, ".info.json"))
            continue;
        char rel[512], err[256];
        snprintf(rel, sizeof rel, "ptex-reference/%s", de->d_name);
        json_value *v = json_parse_file(tu_shared(rel), err, sizeof err);
        cr_assert_not_null(v, "%s: %s", de->d_name, err);
        const json_value *faces = json_get(v, "faces");
        cr_assert_eq(json_len(faces), (int)json_num(json_get(v, "numFaces"), -1), "%s", de->d_name);
        for (int f = 0; f < json_len(faces); f++) {
            const json_value *fi = json_at(faces, f);
            cr_assert_eq(json_num(json_get(fi, "id"), -1), f);
            /* adjedges_byte packs adjedges two bits per edge (ptex-format.md §7) */
            int byte = 0;
            for (int e = 0; e < 4; e++)
                byte |= (int)json_num(json_at(json_get(fi, "adjedges"), e), 0) << (2 * e);
            cr_assert_eq(byte, (int)json_num(json_get(fi, "adjedges_byte"), -1), "%s face %d", de->d_name, f);
        }
        json_free(v);
        n++;
    }
    closedir(d);
    cr_assert_eq(n, 12);
}
