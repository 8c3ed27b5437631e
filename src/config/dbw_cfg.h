/* dbw_cfg.h: the project's INI files (libinih) read through a typed key table.
 *
 * A schema lists every accepted [section] key with its type, range, default
 * (or "required"), the offset of its field in the caller's struct and a short
 * doc. dbw_cfg_load() reads a file against it; everything the file gets wrong
 * is an error with a reason naming the place:
 *     FILE:LINE: [section] key: REASON      (unknown/duplicate key, bad value)
 *     FILE:LINE: [section]: unknown section
 *     FILE: [section] key: missing          (a required key not in the file)
 * Nothing is half-applied: values are parsed into a scratch copy, the schema's
 * optional whole-struct check runs on it, and only then is it copied into the
 * caller's struct. Start-up code only (allocates the scratch copy, does I/O).
 *
 * Value syntax (after inih strips blanks and "  ; comment" tails):
 *   double  a decimal number (dbw_cfg_decimal): hex, hex floats, NaN and inf
 *           are refused naming key and value ("'0x10' is not a decimal number")
 *   int     decimal digits with an optional sign (no 0x hex, no exponent),
 *           stored in an int field
 *   can_id  a CAN identifier, written in hex as the DBC and candump write it
 *           ("0x050"; decimal is refused so that 050 cannot mean 0x32),
 *           stored in an int field
 *   bool    true/false, yes/no, on/off, 1/0 (any case), stored in a bool field
 *   string  stored NUL-terminated in a char[N] field; longer than N-1 is an error
 *   enum    one of the schema's names, stored as its int value in an int field
 * min/max are inclusive bounds for double, int and can_id; for string, min is the
 * minimum length (max ignored); unused for bool and enum. */
#ifndef DBW_CFG_H
#define DBW_CFG_H

#include <stdbool.h>
#include <stddef.h>
#include <stdio.h>

#include "common/dbw_status.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Longest string value --set can carry, and longest section/key name. */
#define DBW_CFG_STRING_MAX 256
#define DBW_CFG_NAME_MAX 64
/* Most keys one schema may have. */
#define DBW_CFG_KEYS_MAX 256

enum dbw_cfg_type {
    DBW_CFG_DOUBLE,
    DBW_CFG_INT,
    DBW_CFG_BOOL,
    DBW_CFG_STRING,
    DBW_CFG_ENUM,
    DBW_CFG_CAN_ID,
};

/* One name of an enum key; an array of them ends with {NULL, 0}. */
struct dbw_cfg_enum_name {
    const char *name;
    int value;
};

/* One accepted key. def is the default in file syntax ("0.5", "true",
 * "vcan0", "lgpc"); def == NULL makes the key required. size is the field's
 * size (sizeof; checked against the type, the buffer size for strings). */
struct dbw_cfg_key {
    const char *section;
    const char *key;
    enum dbw_cfg_type type;
    double min;
    double max;
    const char *def;
    size_t offset;
    size_t size;
    const struct dbw_cfg_enum_name *names; /* DBW_CFG_ENUM only */
    const char *doc;                       /* short doc with the unit */
};

/* Table entry helpers: T is the caller's struct type, f the field. */
#define DBW_CFG_FIELD_SIZE(T, f) sizeof(((T *)0)->f)
#define DBW_CFG_KEY_DOUBLE(T, f, sec, k, lo, hi, def, doc)                                         \
    {                                                                                              \
        sec, k, DBW_CFG_DOUBLE, lo, hi, def, offsetof(T, f), DBW_CFG_FIELD_SIZE(T, f), NULL, doc   \
    }
#define DBW_CFG_KEY_INT(T, f, sec, k, lo, hi, def, doc)                                            \
    {                                                                                              \
        sec, k, DBW_CFG_INT, lo, hi, def, offsetof(T, f), DBW_CFG_FIELD_SIZE(T, f), NULL, doc      \
    }
#define DBW_CFG_KEY_CAN_ID(T, f, sec, k, lo, hi, def, doc)                                         \
    {                                                                                              \
        sec, k, DBW_CFG_CAN_ID, lo, hi, def, offsetof(T, f), DBW_CFG_FIELD_SIZE(T, f), NULL, doc   \
    }
#define DBW_CFG_KEY_BOOL(T, f, sec, k, def, doc)                                                   \
    {                                                                                              \
        sec, k, DBW_CFG_BOOL, 0, 1, def, offsetof(T, f), DBW_CFG_FIELD_SIZE(T, f), NULL, doc       \
    }
#define DBW_CFG_KEY_STRING(T, f, sec, k, minlen, def, doc)                                         \
    {                                                                                              \
        sec, k, DBW_CFG_STRING, minlen, 0, def, offsetof(T, f), DBW_CFG_FIELD_SIZE(T, f), NULL,    \
            doc                                                                                    \
    }
#define DBW_CFG_KEY_ENUM(T, f, sec, k, names, def, doc)                                            \
    {                                                                                              \
        sec, k, DBW_CFG_ENUM, 0, 0, def, offsetof(T, f), DBW_CFG_FIELD_SIZE(T, f), names, doc      \
    }

/* A file format: its keys, the size of the struct they fill, and an optional
 * whole-struct check (physical consistency across keys) that runs on the
 * scratch copy after every key parsed; its err->msg is prefixed with the file
 * name (or "--set section.key") by the caller of the check. */
struct dbw_cfg_schema {
    const char *name; /* what the file is, for messages: "vehicle file" */
    const struct dbw_cfg_key *keys;
    size_t n_keys;
    size_t struct_size;
    dbw_status_t (*check)(const void *cfg, struct dbw_error *err);
};

/* Check a schema itself: names set and unique, sizes matching types, every
 * default parsing and in range, n_keys <= DBW_CFG_KEYS_MAX. A failure is a bug
 * in the table: DBW_E_INTERNAL naming the entry. dbw_cfg_load and
 * dbw_cfg_defaults call it first. */
dbw_status_t dbw_cfg_schema_check(const struct dbw_cfg_schema *s, struct dbw_error *err);

/* Set every key that has a default in cfg (keys without a default and bytes
 * not in the table are left as they are). No whole-struct check. Returns
 * DBW_OK or DBW_E_INTERNAL (bad schema). */
dbw_status_t dbw_cfg_defaults(const struct dbw_cfg_schema *s, void *cfg, struct dbw_error *err);

/* Read the INI file at path into cfg: start from a copy of *cfg, set every
 * default, then every key of the file; reject unknown sections and keys,
 * duplicate keys, keys outside any section, continuation lines, lines longer
 * than the parser's buffer, syntax errors, bad values, and missing required
 * keys; run the schema check. On DBW_OK cfg holds the result; on any failure
 * cfg is unchanged and err says FILE:LINE: [section] key: reason (the first
 * problem found; " (+N more)" counts the others). Statuses: DBW_E_IO (cannot
 * open), DBW_E_PARSE (syntax, unknown, duplicate, missing, bad number),
 * DBW_E_RANGE (out of range), the check's status, DBW_E_INTERNAL (bad schema),
 * DBW_E_NOMEM. */
dbw_status_t dbw_cfg_load(const char *path, const struct dbw_cfg_schema *s, void *cfg,
                          struct dbw_error *err);

/* Apply one command-line override "section.key=value" (the text after
 * --set) to cfg, which already holds a loaded configuration: the key must be
 * in the schema, the value is parsed and range-checked as in a file, then the
 * schema check runs on the result. The section is everything before the last
 * '.' of the name. On failure cfg is unchanged and err says
 * "--set section.key: reason". */
dbw_status_t dbw_cfg_apply_set(const char *assignment, const struct dbw_cfg_schema *s, void *cfg,
                               struct dbw_error *err);

/* Print the effective values of cfg to f as a valid INI file of the schema
 * (sections in table order, doubles in the shortest text that reads back
 * exactly), each key followed by "; doc" when doc is set. Returns DBW_OK or
 * DBW_E_IO if writing failed. */
dbw_status_t dbw_cfg_dump(FILE *f, const struct dbw_cfg_schema *s, const void *cfg);

/* The number syntax of every config and path file (INI values, path CSV
 * fields): the whole of text is an optional sign, decimal digits with an
 * optional '.' (at least one digit), and an optional exponent (e or E, an
 * optional sign, digits). Refused: empty text, blanks, hex integers and hex
 * floats (0x10, 0x1p4), inf, nan, trailing characters, and a magnitude beyond
 * the double range (1e400). A value below the smallest double rounds as
 * strtod rounds it (1e-400 is 0). Returns true and *out on success. */
bool dbw_cfg_decimal(const char *text, double *out);

/* Why dbw_cfg_decimal refused text, for messages ("'%s' is %s"): "not a
 * number", "not a finite number" (nan, inf, 1e400) or "not a decimal number"
 * (0x10, 0x1p4: hex that strtod alone would take). */
const char *dbw_cfg_number_why(const char *text);

/* Find the key [section] key in s; NULL if absent. */
const struct dbw_cfg_key *dbw_cfg_find(const struct dbw_cfg_schema *s, const char *section,
                                       const char *key);

#ifdef __cplusplus
}
#endif

#endif
