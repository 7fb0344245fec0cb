/* cosim native runtime: tables and the math-namespace primitives of the unit form, in C.
 *
 * Every function here is the twin of the Python function of the same name (without the cs_ prefix)
 * in models/cosim_units/primitives.py, written with the same IEEE operations in the same order, so the
 * native and the Python runtime of a unit give the same numbers. Included once by each generated unit.
 */
#ifndef COSIM_RUNTIME_H
#define COSIM_RUNTIME_H

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef struct {
    int rows, cols;
    double *data; /* rows x cols, row-major; owned by the instance, freed with it */
} cs_table;

typedef struct {
    double num;      /* value of a real parameter */
    const char *str; /* value of a string parameter, NULL for a real one */
} cs_arg;

/* Index lo of the interval [x_lo, x_lo+1] of column 0 holding x (binary search; x inside). */
static int cs_locate(const cs_table *t, double x) {
    const double *d = t->data;
    int c = t->cols, lo = 0, hi = t->rows - 1;
    while (hi - lo > 1) {
        int mid = (lo + hi) / 2;
        if (d[mid * c] <= x) lo = mid; else hi = mid;
    }
    return lo;
}

/* interp1: linear interpolation of column 1 over column 0; end values held outside. */
static double cs_interp1(const cs_table *t, double x) {
    const double *d = t->data;
    int c = t->cols, n = t->rows, lo;
    double x0, x1, y0, y1;
    if (x <= d[0]) return d[1];
    if (x >= d[(n - 1) * c]) return d[(n - 1) * c + 1];
    lo = cs_locate(t, x);
    x0 = d[lo * c]; x1 = d[(lo + 1) * c];
    y0 = d[lo * c + 1]; y1 = d[(lo + 1) * c + 1];
    return y0 + (x - x0) * (y1 - y0) / (x1 - x0);
}

/* interp1_slope: slope of interp1 (0 outside the table). */
static double cs_interp1_slope(const cs_table *t, double x) {
    const double *d = t->data;
    int c = t->cols, n = t->rows, lo;
    if (x <= d[0] || x >= d[(n - 1) * c]) return 0.0;
    lo = cs_locate(t, x);
    return (d[(lo + 1) * c + 1] - d[lo * c + 1]) / (d[(lo + 1) * c] - d[lo * c]);
}

/* ------------------------------------------------------------------ table builders */

static int cs_table_alloc(cs_table *out, int rows, int cols, char *err, size_t errlen) {
    out->rows = rows; out->cols = cols;
    out->data = (double *)calloc((size_t)rows * (size_t)cols + 1, sizeof(double));
    if (!out->data) { snprintf(err, errlen, "out of memory for a table of %d x %d", rows, cols); return 1; }
    return 0;
}

/* csv(path): two columns x, y with increasing x; lines not parsing as two numbers are skipped. */
static int cs_build_csv(cs_table *out, const cs_arg *args, int nargs, const char *resources,
                        char *err, size_t errlen) {
    char path[4096], line[4096];
    FILE *fh;
    int n = 0, cap = 64, i;
    double *buf;
    const char *p = (nargs > 0 && args[0].str) ? args[0].str : "";
    if (resources && resources[0] && p[0] != '/')
        snprintf(path, sizeof path, "%s/%s", resources, p);
    else
        snprintf(path, sizeof path, "%s", p);
    fh = fopen(path, "r");
    if (!fh) { snprintf(err, errlen, "cannot read table file '%s': %s", path, strerror(errno)); return 1; }
    buf = (double *)malloc(sizeof(double) * 2 * (size_t)cap);
    if (!buf) { fclose(fh); snprintf(err, errlen, "out of memory reading '%s'", path); return 1; }
    while (fgets(line, sizeof line, fh)) {
        char *s = line, *end1, *end2, *q;
        double x, y;
        for (q = line; *q; q++) if (*q == ';') *q = ',';
        x = strtod(s, &end1);
        if (end1 == s) continue;
        while (*end1 == ' ' || *end1 == '\t') end1++;
        if (*end1 != ',') continue;
        y = strtod(end1 + 1, &end2);
        if (end2 == end1 + 1) continue;
        while (*end2 == ' ' || *end2 == '\t' || *end2 == '\r') end2++;
        if (*end2 != '\n' && *end2 != '\0' && *end2 != ',') continue;
        if (n == cap) {
            double *nb = (double *)realloc(buf, sizeof(double) * 4 * (size_t)cap);
            if (!nb) { free(buf); fclose(fh); snprintf(err, errlen, "out of memory reading '%s'", path); return 1; }
            buf = nb; cap *= 2;
        }
        buf[2 * n] = x; buf[2 * n + 1] = y; n++;
    }
    fclose(fh);
    if (n < 2) {
        free(buf);
        snprintf(err, errlen, "table file '%s': needs at least 2 rows of 'x, y' numbers, found %d", path, n);
        return 1;
    }
    for (i = 1; i < n; i++) {
        if (!(buf[2 * i] > buf[2 * (i - 1)])) {
            snprintf(err, errlen, "table file '%s': x must increase (row %d: %.17g -> %.17g)", path, i + 1,
                     buf[2 * (i - 1)], buf[2 * i]);
            free(buf);
            return 1;
        }
    }
    out->rows = n; out->cols = 2; out->data = buf;
    return 0;
}

#endif
