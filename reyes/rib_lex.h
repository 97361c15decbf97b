/* rib_lex.h: the tokenizer for ASCII RIB.
 * SPDX-License-Identifier: Apache-2.0
 *
 * A lexer reads one whole RIB file held in memory.  Input that starts with
 * the gzip magic bytes (1f 8b) is inflated with zlib first, so compressed
 * archives read like plain ones.  Tokens are request names, numbers,
 * strings (with C-like escapes) and the two array brackets; '#' comments,
 * including '##' structure comments, are skipped.  Every token carries the
 * line and column (both from 1, columns in bytes) where it starts.
 *
 * The binary RIB encoding (bytes 0x80-0xff between tokens) is reported as
 * unsupported rather than misread as text.  A lexer is single-threaded and
 * owns nothing outside itself. */
#ifndef RY_RIB_LEX_H
#define RY_RIB_LEX_H

#include <stddef.h>

#include "err.h"

typedef enum {
    RYI_TK_EOF,
    RYI_TK_NAME,   /* a request name: [A-Za-z_][A-Za-z0-9_]* */
    RYI_TK_STRING, /* text is the decoded string (escapes resolved) */
    RYI_TK_NUMBER, /* num holds the value (always finite) */
    RYI_TK_LBRACK,
    RYI_TK_RBRACK
} ryi_tk;

typedef struct ryi_token {
    ryi_tk kind;
    int line, col;
    double num;
    const char *text; /* NAME/STRING: valid until the next ryi_lex_next */
    size_t len;       /* bytes in text (strings may hold NUL) */
} ryi_token;

typedef struct ryi_lex ryi_lex;

/* Creates a lexer over data[0..len), which must stay valid and unchanged
 * while the lexer lives (gzip input is inflated into a copy the lexer
 * owns).  `file` is only used in messages and must outlive the lexer.
 * Returns 0, or RY_ENOMEM / RY_EPARSE (corrupt gzip) with err filled. */
int ryi_lex_new(const char *file, const char *data, size_t len, ryi_lex **out, ry_err *err);
void ryi_lex_free(ryi_lex *lx);

/* Reads the next token into *tok.  Returns 0, or RY_EPARSE / RY_EUNSUP /
 * RY_ENOMEM with "file:line:col: ..." in err. */
int ryi_lex_next(ryi_lex *lx, ryi_token *tok, ry_err *err);

/* Describes a token for "expected X, got Y" messages: "number 3",
 * "string \"abc\"", "'['", "request Foo", "end of file".  Writes into buf. */
const char *ryi_tk_describe(const ryi_token *tok, char *buf, size_t n);

const char *ryi_lex_file(const ryi_lex *lx);

#endif
