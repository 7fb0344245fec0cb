/* cosim native runtime: tables and the math-namespace primitives of the unit form, in C.
 *
 * Every function here is the twin of the Python function of the same name (without the cs_ prefix)
 * in models/cosim_units/primitives.py, written with the same IEEE operations in the same order, so the
 * native and the Python runtime of a unit give the same numbers. Included once by each generated unit.
 */
#ifndef COSIM_RUNTIME_H
#define COSIM_RUNTIME_H

#include <errno.h>
#include <stdint.h>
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

/* ------------------------------------------------------------------ road primitives (cosim_units.roads) */

/* sines: sum_i a_i sin(w_i s + phi_i), rows a, w, phi, a w, in row order. */
static double cs_sines(const cs_table *t, double s) {
    const double *d = t->data;
    double acc = 0.0;
    int i;
    for (i = 0; i < t->rows; i++) acc = acc + d[4 * i] * sin(d[4 * i + 1] * s + d[4 * i + 2]);
    return acc;
}

/* sines_slope: sum_i (a_i w_i) cos(w_i s + phi_i). */
static double cs_sines_slope(const cs_table *t, double s) {
    const double *d = t->data;
    double acc = 0.0;
    int i;
    for (i = 0; i < t->rows; i++) acc = acc + d[4 * i + 3] * cos(d[4 * i + 1] * s + d[4 * i + 2]);
    return acc;
}

/* quintic / quintic_slope: a periodic node table of road_iso8608_grid (header N, N / L, L; planes h, m = dx h',
   a = dx^2 h'' of N + 1 values: nodes 0 .. N - 1 and node 0 again), quintic Hermite over the segment holding s
   (primitives._segment, same operations in the same order; node index floor(s N / L) mod N by a mask, N a
   power of two). 0 while the table is not built, NaN for a non-finite s (or |s| N / L >= 2^62). */
/* a hint that the cache line after that of p will be read (a moving point reads the nodes in order); no effect
   on any value, never a fault (an address, not a read) */
#define CS_PREFETCH(p) __builtin_prefetch((const void *)((uintptr_t)(p) + 64))
#define CS_INLINE static inline __attribute__((always_inline))
#define CS_GRID_LIMIT 4611686018427387904.0 /* 2^62 */
CS_INLINE double cs_segment(const cs_table *t, double s, double *u, double c[6]) {
    const double *d = t->data, *p;
    double x = s * d[1], f = floor(x), dp;
    long long n = (long long)d[0];
    *u = x - f;
    p = d + 3 + ((long long)f & (n - 1));
    CS_PREFETCH(p); CS_PREFETCH(p + n + 1); CS_PREFETCH(p + 2 * n + 2);
    c[0] = p[0]; c[1] = p[n + 1]; c[2] = p[2 * n + 2];                /* p0, m0, a0 */
    dp = p[1] - p[0];
    c[3] = 10.0 * dp - 6.0 * p[n + 1] - 4.0 * p[n + 2] - 1.5 * p[2 * n + 2] + 0.5 * p[2 * n + 3];
    c[4] = -15.0 * dp + 8.0 * p[n + 1] + 7.0 * p[n + 2] + 1.5 * p[2 * n + 2] - p[2 * n + 3];
    c[5] = 6.0 * dp - 3.0 * p[n + 1] - 3.0 * p[n + 2] - 0.5 * p[2 * n + 2] + 0.5 * p[2 * n + 3];
    return d[1];
}

CS_INLINE double cs_quintic(const cs_table *t, double s) {
    double u, c[6];
    if (t->rows < 3 || !t->data) return 0.0;
    if (!(fabs(s * t->data[1]) < CS_GRID_LIMIT)) return NAN;
    cs_segment(t, s, &u, c);
    return c[0] + u * (c[1] + u * (0.5 * c[2] + u * (c[3] + u * (c[4] + u * c[5]))));
}

CS_INLINE double cs_quintic_slope(const cs_table *t, double s) {
    double u, c[6], inv;
    if (t->rows < 3 || !t->data) return 0.0;
    if (!(fabs(s * t->data[1]) < CS_GRID_LIMIT)) return NAN;
    inv = cs_segment(t, s, &u, c);
    return inv * (c[1] + u * (c[2] + u * (3.0 * c[3] + u * (4.0 * c[4] + u * (5.0 * c[5])))));
}

static double cs_horner_col(const cs_table *t, double x, int col) {
    const double *d = t->data;
    int n = t->rows, i;
    double acc;
    if (n < 1) return 0.0; /* table not built yet (initialization mode) */
    acc = d[2 * (n - 1) + col];
    for (i = n - 2; i >= 0; i--) acc = d[2 * i + col] + acc * x;
    return acc;
}

/* horner / horner_slope: power series of column 0 / 1 (numpy polyval's order). */
static double cs_horner(const cs_table *t, double x) { return cs_horner_col(t, x, 0); }
static double cs_horner_slope(const cs_table *t, double x) { return cs_horner_col(t, x, 1); }

static double cs_clenshaw_col(const cs_table *t, double x, int col) {
    const double *d = t->data;
    int n = t->rows, i;
    double x2, c0, c1, tmp;
    if (n < 1) return 0.0; /* table not built yet (initialization mode) */
    if (n == 1) return d[col];
    if (n == 2) return d[col] + d[2 + col] * x;
    x2 = 2.0 * x;
    c0 = d[2 * (n - 2) + col]; c1 = d[2 * (n - 1) + col];
    for (i = n - 3; i >= 0; i--) {
        tmp = c0;
        c0 = d[2 * i + col] - c1;
        c1 = tmp + c1 * x2;
    }
    return c0 + c1 * x;
}

/* clenshaw / clenshaw_slope: Chebyshev series of column 0 / 1 (numpy chebval's order). */
static double cs_clenshaw(const cs_table *t, double x) { return cs_clenshaw_col(t, x, 0); }
static double cs_clenshaw_slope(const cs_table *t, double x) { return cs_clenshaw_col(t, x, 1); }

/* interval of column 0 holding x (clipped into the table) and the local coordinate u in [0, 1] */
static int cs_interval(const cs_table *t, double x, double *u) {
    const double *d = t->data;
    int c = t->cols, n = t->rows, lo;
    if (x < d[0]) x = d[0];
    if (x > d[(n - 1) * c]) x = d[(n - 1) * c];
    lo = cs_locate(t, x);
    *u = (x - d[lo * c]) / (d[(lo + 1) * c] - d[lo * c]);
    return lo;
}

static int cs_inside(const cs_table *t, double x) {
    return x >= t->data[0] && x <= t->data[(t->rows - 1) * t->cols];
}

/* a road table not built yet (initialization mode, before the builders ran): the primitives give 0 */
#define CS_UNBUILT(t) ((t)->rows < 2 || !(t)->data)

/* linear: h0 + u (h1 - h0) over rows x, h, slope; ends held. */
static double cs_linear(const cs_table *t, double x) {
    const double *d = t->data;
    int c = t->cols, lo;
    double u, h0;
    if (CS_UNBUILT(t)) return 0.0;
    lo = cs_interval(t, x, &u);
    h0 = d[lo * c + 1];
    return h0 + u * (d[(lo + 1) * c + 1] - h0);
}

static double cs_linear_slope(const cs_table *t, double x) {
    const double *d = t->data;
    int c = t->cols, lo;
    double u;
    if (CS_UNBUILT(t)) return 0.0;
    if (!cs_inside(t, x)) return 0.0;
    lo = cs_interval(t, x, &u);
    return (d[(lo + 1) * c + 1] - d[lo * c + 1]) / (d[(lo + 1) * c] - d[lo * c]);
}

/* hermite: cubic Hermite over rows x, h, node slope (pchip slopes from the builder); ends held. */
static double cs_hermite(const cs_table *t, double x) {
    const double *d = t->data;
    int c = t->cols, lo;
    double u, dx, u2, u3, hv;
    if (CS_UNBUILT(t)) return 0.0;
    lo = cs_interval(t, x, &u);
    dx = d[(lo + 1) * c] - d[lo * c];
    u2 = u * u;
    u3 = u * u * u;
    hv = (2.0 * u3 - 3.0 * u2 + 1.0) * d[lo * c + 1] + (u3 - 2.0 * u2 + u) * dx * d[lo * c + 2];
    return hv + (-2.0 * u3 + 3.0 * u2) * d[(lo + 1) * c + 1] + (u3 - u2) * dx * d[(lo + 1) * c + 2];
}

static double cs_hermite_slope(const cs_table *t, double x) {
    const double *d = t->data;
    int c = t->cols, lo;
    double u, dx, u2, dh;
    if (CS_UNBUILT(t)) return 0.0;
    if (!cs_inside(t, x)) return 0.0;
    lo = cs_interval(t, x, &u);
    dx = d[(lo + 1) * c] - d[lo * c];
    u2 = u * u;
    dh = (6.0 * u2 - 6.0 * u) * (d[lo * c + 1] - d[(lo + 1) * c + 1]) / dx;
    return dh + (3.0 * u2 - 4.0 * u + 1.0) * d[lo * c + 2] + (3.0 * u2 - 2.0 * u) * d[(lo + 1) * c + 2];
}

/* outside: 1 where x lies outside column 0's range (linear and hermite hold the end value there), else 0. */
static double cs_outside(const cs_table *t, double x) {
    if (CS_UNBUILT(t)) return 0.0;
    return cs_inside(t, x) ? 0.0 : 1.0;
}

/* wrap: x moved into [x_first, x_last] by whole periods. */
static double cs_wrap(const cs_table *t, double x) {
    const double *d = t->data;
    double x0, p, r;
    if (CS_UNBUILT(t)) return x;
    x0 = d[0];
    p = d[(t->rows - 1) * t->cols] - x0;
    r = fmod(x - x0, p);
    if (r < 0.0) r = r + p;
    return x0 + r;
}

/* ------------------------------------------------------------------ road table builders */

/* SplitMix64 (Steele, Lea, Flood 2014): advances *state, returns 64 random bits. */
static unsigned long long cs_splitmix64(unsigned long long *state) {
    unsigned long long z;
    *state += 0x9E3779B97F4A7C15ULL;
    z = *state;
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    return z ^ (z >> 31);
}

static const char *cs_arg_str(const cs_arg *args, int nargs, int i) {
    return (i < nargs && args[i].str) ? args[i].str : "";
}

static double cs_arg_num(const cs_arg *args, int nargs, int i) {
    return i < nargs ? args[i].num : 0.0;
}

static int cs_table_set(cs_table *out, int rows, int cols, const double *values, char *err, size_t errlen) {
    int i;
    if (cs_table_alloc(out, rows, cols, err, errlen)) return 1;
    for (i = 0; i < rows * cols; i++) out->data[i] = values[i];
    return 0;
}

/* Python repr-like text of a coefficient entry for messages: the entry itself, trimmed. */
static void cs_trim(const char *s, size_t len, char *buf, size_t buflen) {
    size_t a = 0, b = len;
    while (a < b && (s[a] == ' ' || s[a] == '\t' || s[a] == '\n' || s[a] == '\r')) a++;
    while (b > a && (s[b - 1] == ' ' || s[b - 1] == '\t' || s[b - 1] == '\n' || s[b - 1] == '\r')) b--;
    if (b - a >= buflen) b = a + buflen - 1;
    memcpy(buf, s + a, b - a);
    buf[b - a] = '\0';
}

/* road_polynomial(kind, coefficients, basis): rows (c_k, d_k), d the derivative coefficients. */
static int cs_build_road_polynomial(cs_table *out, const cs_arg *args, int nargs, const char *resources,
                                    char *err, size_t errlen) {
    const char *kind = cs_arg_str(args, nargs, 0), *text = cs_arg_str(args, nargs, 1);
    int cheb = strcmp(cs_arg_str(args, nargs, 2), "chebyshev") == 0;
    double c[64], der[64], w[64];
    int n = 0, j, count = 0;
    const char *p = text;
    (void)resources;
    if (strcmp(kind, "polynomial") != 0) {
        double zero[2] = {0.0, 0.0};
        return cs_table_set(out, 1, 2, zero, err, errlen);
    }
    for (;;) {
        const char *q = p;
        char item[256];
        char *end;
        double v;
        while (*q && *q != ',' && *q != ';') q++;
        cs_trim(p, (size_t)(q - p), item, sizeof item);
        if (item[0]) {
            count++;
            v = strtod(item, &end);
            if (end == item || *end != '\0') {
                snprintf(err, errlen, "coefficients: '%s' is not a number", item); return 1;
            }
            if (!isfinite(v)) { snprintf(err, errlen, "coefficients: '%s' is not finite", item); return 1; }
            if (n < 64) c[n] = v;
            n++;
        }
        if (!*q) break;
        p = q + 1;
    }
    (void)count;
    if (n == 0) { snprintf(err, errlen, "coefficients: no number given"); return 1; }
    if (n > 50) {
        snprintf(err, errlen, "coefficients: degree %d exceeds the maximum 49 (%d coefficients given)", n - 1, n);
        return 1;
    }
    for (j = 0; j < n; j++) { der[j] = 0.0; w[j] = c[j]; }
    if (cheb) {
        for (j = n - 1; j > 2; j--) {
            der[j - 1] = (2.0 * j) * w[j];
            w[j - 2] = w[j - 2] + (j * w[j]) / (j - 2);
        }
        if (n - 1 > 1) der[1] = 4.0 * w[2];
        if (n > 1) der[0] = w[1];
    } else {
        for (j = n - 1; j > 0; j--) der[j - 1] = j * c[j];
    }
    if (cs_table_alloc(out, n, 2, err, errlen)) return 1;
    for (j = 0; j < n; j++) { out->data[2 * j] = c[j]; out->data[2 * j + 1] = der[j]; }
    return 0;
}

static int cs_sign(double v) { return v > 0.0 ? 1 : (v < 0.0 ? -1 : 0); }

/* pchip node slopes (Fritsch & Carlson) of n nodes x, h into m. */
static void cs_pchip_slopes(const double *x, const double *h, int n, double *m, double *dx, double *dl) {
    int i, e;
    for (i = 0; i < n - 1; i++) { dx[i] = x[i + 1] - x[i]; dl[i] = (h[i + 1] - h[i]) / dx[i]; }
    for (i = 0; i < n; i++) m[i] = 0.0;
    if (n == 2) { m[0] = dl[0]; m[1] = dl[0]; return; }
    for (i = 1; i < n - 1; i++) {
        if (dl[i - 1] * dl[i] > 0.0) {
            double w1 = 2.0 * dx[i] + dx[i - 1], w2 = dx[i] + 2.0 * dx[i - 1];
            m[i] = (w1 + w2) / (w1 / dl[i - 1] + w2 / dl[i]);
        }
    }
    for (e = 0; e < 2; e++) {
        double h0 = e ? dx[n - 2] : dx[0], h1 = e ? dx[n - 3] : dx[1];
        double d0 = e ? dl[n - 2] : dl[0], d1 = e ? dl[n - 3] : dl[1], v;
        v = ((2.0 * h0 + h1) * d0 - h0 * d1) / (h0 + h1);
        if (cs_sign(v) != cs_sign(d0)) v = 0.0;
        else if (cs_sign(d0) != cs_sign(d1) && fabs(v) > fabs(3.0 * d0)) v = 3.0 * d0;
        m[e ? n - 1 : 0] = v;
    }
}

/* road_table(kind, table_file, interpolation): rows (x, h, node slope) from a CSV file. */
static int cs_build_road_table(cs_table *out, const cs_arg *args, int nargs, const char *resources,
                               char *err, size_t errlen) {
    const char *kind = cs_arg_str(args, nargs, 0);
    int pchip = strcmp(cs_arg_str(args, nargs, 2), "pchip") == 0, n, i;
    cs_arg path;
    cs_table raw;
    double *x, *h, *m, *dx, *dl;
    if (strcmp(kind, "table") != 0) {
        double flat[6] = {0.0, 0.0, 0.0, 1.0, 0.0, 0.0};
        return cs_table_set(out, 2, 3, flat, err, errlen);
    }
    if (!cs_arg_str(args, nargs, 1)[0]) {
        snprintf(err, errlen, "choice 'table' needs its CSV file: table_file of a road (distance, height in m), spring_table or damper_table of a tyre or suspension (compression m or rate m/s, force N)");
        return 1;
    }
    path.num = 0.0; path.str = cs_arg_str(args, nargs, 1);
    if (cs_build_csv(&raw, &path, 1, resources, err, errlen)) return 1;
    n = raw.rows;
    x = (double *)malloc(sizeof(double) * 5 * (size_t)n);
    if (!x) { free(raw.data); snprintf(err, errlen, "out of memory for a road table of %d rows", n); return 1; }
    h = x + n; m = h + n; dx = m + n; dl = dx + n;
    for (i = 0; i < n; i++) { x[i] = raw.data[2 * i]; h[i] = raw.data[2 * i + 1]; }
    free(raw.data);
    if (pchip) cs_pchip_slopes(x, h, n, m, dx, dl); else for (i = 0; i < n; i++) m[i] = 0.0;
    if (cs_table_alloc(out, n, 3, err, errlen)) { free(x); return 1; }
    for (i = 0; i < n; i++) { out->data[3 * i] = x[i]; out->data[3 * i + 1] = h[i]; out->data[3 * i + 2] = m[i]; }
    free(x);
    return 0;
}

/* road_iso8608(kind, road_class, seed, length, n_waves): waves (a, w, phi, a w); see primitives.iso8608_table. */
static int cs_build_road_iso8608(cs_table *out, const cs_arg *args, int nargs, const char *resources,
                                 char *err, size_t errlen) {
    const char *kind = cs_arg_str(args, nargs, 0), *cls = cs_arg_str(args, nargs, 1);
    const char *classes = "ABCDEFGH";
    double seed = cs_arg_num(args, nargs, 2), length = cs_arg_num(args, nargs, 3);
    double n_waves = cs_arg_num(args, nargs, 4), n_min = 0.011, n_max = 2.83;
    double k_lo, k_hi, gd0, k, *ks;
    unsigned long long state;
    int count, nk = 0, i, ci;
    (void)resources;
    if (strcmp(kind, "iso8608") != 0) {
        double zero[4] = {0.0, 0.0, 0.0, 0.0};
        return cs_table_set(out, 1, 4, zero, err, errlen);
    }
    if (strlen(cls) != 1 || !strchr(classes, cls[0])) {
        snprintf(err, errlen, "ISO8608: road_class must be one of ABCDEFGH, got '%s'", cls); return 1;
    }
    ci = (int)(strchr(classes, cls[0]) - classes);
    if (!(length > 0.0)) { snprintf(err, errlen, "ISO8608: length must be > 0 m, got %.17g", length); return 1; }
    k_lo = ceil(n_min * length);
    if (k_lo < 1.0) k_lo = 1.0;
    k_hi = floor(n_max * length);
    if (k_hi < k_lo) {
        snprintf(err, errlen, "ISO8608: no harmonic of 1/length = %g cycles/m in [%g, %g]", 1.0 / length, n_min,
                 n_max);
        return 1;
    }
    count = (int)floor(n_waves + 0.5);
    {
        size_t cap = count < 1 ? (size_t)(k_hi - k_lo + 1.0) : (size_t)count;
        ks = (double *)malloc(sizeof(double) * (cap + 1));
        if (!ks) { snprintf(err, errlen, "out of memory for %zu ISO 8608 waves", cap); return 1; }
    }
    if (count < 1) {
        for (k = k_lo; k <= k_hi; k = k + 1.0) ks[nk++] = k;
    } else {
        for (i = 0; i < count; i++) {
            k = count == 1 ? k_lo : floor(k_lo * exp(log(k_hi / k_lo) * ((double)i / (count - 1.0))) + 0.5);
            if (nk == 0 || k > ks[nk - 1]) ks[nk++] = k;
        }
    }
    gd0 = 16e-6 * pow(4.0, (double)ci);
    state = (unsigned long long)(long long)floor(seed + 0.5);
    if (cs_table_alloc(out, nk, 4, err, errlen)) { free(ks); return 1; }
    for (i = 0; i < nk; i++) {
        double lo = i == 0 ? ks[i] - 0.5 : 0.5 * (ks[i - 1] + ks[i]);
        double hi = i == nk - 1 ? ks[i] + 0.5 : 0.5 * (ks[i] + ks[i + 1]);
        double n = ks[i] / length, a, w;
        double u = (double)(cs_splitmix64(&state) >> 11) * 1.1102230246251565e-16;
        a = sqrt(2.0 * (gd0 * pow(n / 0.1, -2.0)) * ((hi - lo) / length));
        w = 2.0 * 3.141592653589793 * n;
        out->data[4 * i] = a; out->data[4 * i + 1] = w;
        out->data[4 * i + 2] = 2.0 * 3.141592653589793 * u; out->data[4 * i + 3] = a * w;
    }
    free(ks);
    return 0;
}

/* Twiddles of cs_fft: wr[j] + i wi[j] = exp(2 pi i j / n), j < n / 2 (libm cos / sin; primitives._twiddles). */
static void cs_twiddles(long n, double *wr, double *wi) {
    long j;
    for (j = 0; j < n / 2; j++) {
        wr[j] = cos(2.0 * 3.141592653589793 * (double)j / (double)n);
        wi[j] = sin(2.0 * 3.141592653589793 * (double)j / (double)n);
    }
}

/* In place: y_j = sum_k x_k exp(+2 pi i j k / n), n a power of two; iterative radix-2 (bit-reversal
   permutation, then log2 n butterfly stages over the twiddles of cs_twiddles); primitives._fft, same
   operations on every element. Each stage first copies its twiddles wr[j n / m] side by side into tw (n
   doubles of scratch): the butterflies then read them in order (a 65536-point transform 3.3 -> 2.3 ms). */
static void cs_fft(long n, double *xr, double *xi, const double *wr, const double *wi, double *tw) {
    long i, j, b, m, h, r = 0;
    for (i = 0; i < n; i++) { /* r = bit reversal of i, advanced by a reversed increment */
        if (r > i) {
            double tr = xr[i], ti = xi[i];
            xr[i] = xr[r]; xi[i] = xi[r]; xr[r] = tr; xi[r] = ti;
        }
        for (b = n >> 1; b > 0 && (r & b); b >>= 1) r ^= b;
        r |= b;
    }
    for (m = 2; m <= n; m = 2 * m) {
        long stride = n / m;
        double *twr = tw, *twi = tw + n / 2;
        h = m / 2;
        for (j = 0; j < h; j++) { twr[j] = wr[j * stride]; twi[j] = wi[j * stride]; }
        for (b = 0; b < n; b += m) {
            double *ar = xr + b, *ai = xi + b, *br = ar + h, *bi = ai + h;
            for (j = 0; j < h; j++) {
                double cr = twr[j], ci = twi[j];
                double vr = br[j], vi = bi[j], ur = ar[j], ui = ai[j];
                double tr = vr * cr - vi * ci, ti = vr * ci + vi * cr;
                ar[j] = ur + tr; ai[j] = ui + ti;
                br[j] = ur - tr; bi[j] = ui - ti;
            }
        }
    }
}

/* road_iso8608_grid(kind, road_class, seed, length, n_waves[, nodes]): the road_iso8608 waves tabulated on N
   uniform nodes over [0, length) for quintic; see primitives.grid_table (N: nodes, or 0 / absent: the least
   power of two >= max(64, 16 k_max)). */
static int cs_build_road_iso8608_grid(cs_table *out, const cs_arg *args, int nargs, const char *resources,
                                      char *err, size_t errlen) {
    cs_table w;
    double length = cs_arg_num(args, nargs, 3), nodes = cs_arg_num(args, nargs, 5), kb = 2.83 * length;
    double delta, *wr, *d, *hp, *mp, *ap;
    long kmax = 0, n, i, *ks;
    int pass;
    const long max_nodes = 1L << 24;
    if (strcmp(cs_arg_str(args, nargs, 0), "iso8608") != 0) {
        double zero[3] = {0.0, 0.0, 0.0};
        return cs_table_set(out, 1, 3, zero, err, errlen);
    }
    /* the highest harmonic is floor(kb): too many nodes fail before the waves are built */
    if (nodes < 1.0 && length > 0.0 && (kb >= 9007199254740992.0 || 16.0 * floor(kb) > (double)max_nodes)) {
        snprintf(err, errlen, "ISO8608: length %g m needs more than %ld grid nodes (16 per shortest wave); use a "
                 "length of at most %.0f m", length, max_nodes, floor((double)(max_nodes / 16) / 2.83));
        return 1;
    }
    if (cs_build_road_iso8608(&w, args, nargs, resources, err, errlen)) return 1;
    ks = (long *)malloc(sizeof(long) * (size_t)w.rows);
    if (!ks) { free(w.data); snprintf(err, errlen, "out of memory for the ISO 8608 grid"); return 1; }
    for (i = 0; i < w.rows; i++) {
        ks[i] = (long)floor(w.data[4 * i + 1] * length / (2.0 * 3.141592653589793) + 0.5);
        if (ks[i] > kmax) kmax = ks[i];
    }
    n = (long)nodes;
    if (n < 1) {
        n = 64;
        while (n < 16 * kmax && n <= max_nodes) n = 2 * n;
    }
    if ((n & (n - 1)) || n <= 2 * kmax || n > max_nodes) {
        snprintf(err, errlen, "ISO8608: grid nodes must be a power of two > 2 k_max = %ld and <= %ld, got %ld",
                 2 * kmax, max_nodes, n);
        free(ks); free(w.data); return 1;
    }
    /* memory touched: the table (3 planes) and the twiddles; the planes h, m are the FFTs' work arrays
       (the curvature transform first, its result moved to plane a, then the height / slope transform) */
    wr = (double *)malloc(sizeof(double) * 2 * (size_t)n);  /* twiddles (n), the transforms' scratch (n) */
    if (!wr || cs_table_alloc(out, (int)n + 2, 3, err, errlen)) {
        if (!wr) snprintf(err, errlen, "out of memory for an ISO 8608 grid of %ld nodes", n);
        free(wr); free(ks); free(w.data); return 1;
    }
    d = out->data;
    hp = d + 3; mp = hp + n + 1; ap = mp + n + 1;
    delta = length / (double)n;
    cs_twiddles(n, wr, wr + n / 2);
    for (pass = 0; pass < 2; pass++) {
        for (i = 0; i < w.rows; i++) {
            long k = ks[i];
            double a = w.data[4 * i], wk = w.data[4 * i + 1], phi = w.data[4 * i + 2], aw = w.data[4 * i + 3];
            double cp, sp, cr, ci, g, dr, di, g2;
            if (k < 1) continue;
            cp = cos(phi); sp = sin(phi);
            if (pass == 0) {
                g2 = -(aw * wk) * (delta * delta);
                hp[k] = hp[k] + g2 * cp;
                mp[k] = mp[k] + g2 * sp;
                continue;
            }
            cr = a * cp; ci = a * sp;
            g = aw * delta;
            dr = g * cp; di = g * sp;
            hp[k] = hp[k] + (0.5 * ci - 0.5 * di);
            mp[k] = mp[k] + (0.5 * dr - 0.5 * cr);
            hp[n - k] = hp[n - k] + (0.5 * ci + 0.5 * di);
            mp[n - k] = mp[n - k] + (0.5 * cr + 0.5 * dr);
        }
        cs_fft(n, hp, mp, wr, wr + n / 2, wr + n);
        if (pass == 0) {
            memcpy(ap, mp, sizeof(double) * (size_t)n);
            memset(hp, 0, sizeof(double) * 2 * (size_t)(n + 1));
        }
    }
    hp[n] = hp[0]; mp[n] = mp[0]; ap[n] = ap[0];
    d[0] = (double)n; d[1] = (double)n / length; d[2] = length;
    free(wr); free(ks); free(w.data);
    return 0;
}

#endif
