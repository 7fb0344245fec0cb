/* _frameloop.c - the frame loop of a native unit's worker (header _frameloop.h; docs/isolation.md).
 *
 * The same records, FMI calls and futex words as the worker's Python loop (worker.py: Host.serve, Host._batch,
 * Part.run, Part.sleep, Part.finish), in the same order with the same doubles (a part that ended answers in its
 * quiet word, protocol.UNIT_WORDS, instead of a reply frame; a stopped one writes its reply): a set op's values
 * are gains[i] * values[slots[i]] + offsets[i] (numpy's product then sum, compiled with -ffp-contract=off: the
 * same bits). Lock-free reads of the progress words rely on x86-64's total store order, as futex.py states. */
#define _GNU_SOURCE
#include "_frameloop.h"

#include <errno.h>
#include <linux/futex.h>
#include <poll.h>
#include <string.h>
#include <sys/syscall.h>
#include <time.h>
#include <unistd.h>

typedef int (*get_fn)(void *, const unsigned int *, size_t, double *);
typedef int (*set_fn)(void *, const unsigned int *, size_t, const double *);
typedef int (*step_fn)(void *, double, double, int);

#define COUNT_MASK 0xFFFFFFu
#define COUNT_HALF 0x800000u
#define ALL 0x7FFFFFFF
#define HEADER 5   /* protocol.HEADER: uint8 operation or status, uint32 length */
#define RECORD 5   /* protocol.RECORD: uint8 kind, uint32 argument */

static uint32_t load(const uint32_t *w) { return __atomic_load_n(w, __ATOMIC_ACQUIRE); }

static long futex(uint32_t *addr, int op, uint32_t val, const struct timespec *ts, uint32_t *addr2, uint32_t val3) {
    return syscall(SYS_futex, addr, op, val, ts, addr2, val3);
}

/* futex.bump: add 1 to *w and wake its sleepers (FUTEX_WAKE_OP on the word itself). */
static void bump(uint32_t *w) {
    futex(w, FUTEX_WAKE_OP, ALL, NULL, w, FUTEX_OP(FUTEX_OP_ADD, 1, FUTEX_OP_CMP_EQ, 0));
}

/* Part.sleep: until the command pipe has data, sleeping on the parked part's bell (read before the pipe is
 * looked at: a frame written after that look comes with a ring). */
static void sleep_parked(fl_ctx *c) {
    static const struct timespec limit = {1, 0};  /* worker.BELL_WAIT */
    fl_part *p = &c->parts[c->parked];
    uint32_t *bell = p->words + p->bell;
    uint32_t rung = load(bell);
    struct pollfd fd = {(int)c->cmd, POLLIN, 0};
    if (poll(&fd, 1, 0) > 0) return;
    futex(bell, FUTEX_WAIT, rung, &limit, NULL, 0);
}

static int write_all(int fd, const char *data, size_t n) {
    while (n > 0) {
        ssize_t w = write(fd, data, n);
        if (w < 0) {
            if (errno == EINTR) continue;
            return -1;
        }
        data += w;
        n -= (size_t)w;
    }
    return 0;
}

static uint32_t u32(const char *p) {
    uint32_t v;
    memcpy(&v, p, 4);
    return v;
}

/* 1 when payload [p, end) is a frame of an exchange this loop runs: a join of one of its parts, queued sets,
 * checks and steps of its unit, the part last. */
static int plain(const fl_ctx *c, const char *p, const char *end) {
    uint32_t part;
    if (end - p < RECORD + 4 || p[0] != FL_REC_JOIN) return 0;
    part = u32(p + 1);
    if (part >= (uint32_t)c->nparts) return 0;
    p += RECORD + 4;
    while (end - p >= RECORD) {
        int kind = p[0];
        uint32_t arg = u32(p + 1);
        p += RECORD;
        if (kind == FL_REC_PART) return arg == part && p == end;
        if (kind == FL_REC_SET || kind == FL_REC_CHECK) {
            if (arg >= (uint32_t)c->nblocks || c->blocks[arg].n < 0 || end - p < 8 * c->blocks[arg].n) return 0;
            p += 8 * c->blocks[arg].n;
        } else if (kind == FL_REC_STEP) {
            if ((int64_t)arg != c->index || end - p < 16) return 0;
            p += 16;
        } else {
            return 0;
        }
    }
    return 0;
}

/* A failed FMI call (status above fmi2Warning, or an error logged during it): its record for Python. */
static int failed(fl_ctx *c, int64_t kind, int64_t block, int64_t status, int64_t before) {
    c->kind = kind;
    c->block = block;
    c->status = status;
    c->before = before;
    return FL_FAILED;
}

static int set_block(fl_ctx *c, int64_t h, int64_t kind) {
    fl_block *b = &c->blocks[h];
    int64_t before = *c->errors;
    int st;
    if (b->n == 0) return 0;
    st = ((set_fn)b->set)(c->component, b->vr, (size_t)b->n, b->buf);
    return st > 1 || *c->errors > before ? failed(c, kind, h, st, before) : 0;
}

static int get_block(fl_ctx *c, int64_t h, int64_t kind) {
    fl_block *b = &c->blocks[h];
    int64_t before = *c->errors;
    int st;
    if (b->n == 0) return 0;
    st = ((get_fn)b->get)(c->component, b->vr, (size_t)b->n, b->buf);
    return st > 1 || *c->errors > before ? failed(c, kind, h, st, before) : 0;
}

/* Part.run: 0, 1 (stopped: another unit's part failed), or FL_FAILED. */
static int run_part(fl_ctx *c, fl_part *p, uint32_t k) {
    static const struct timespec limit = {0, 50000000};  /* worker.PART_WAIT */
    int64_t i, j, rc;
    for (i = 0; i < p->nops; i++) {
        fl_op *op = &p->ops[i];
        fl_block *b = &c->blocks[op->block];
        c->position = op->position;
        if (op->get) {
            *c->running = FL_REC_GET;
            if ((rc = get_block(c, op->block, FL_REC_GET)) != 0) return (int)rc;
            for (j = 0; j < op->n; j++) p->values[op->slots[j]] = b->buf[j];
            if (op->publish) bump(p->words + p->mine);
            continue;
        }
        for (j = 0; j < op->nwaits; j++) {
            uint32_t *w = p->words + op->waits[3 * j];
            uint32_t target = ((uint32_t)k * (uint32_t)op->waits[3 * j + 1] + (uint32_t)op->waits[3 * j + 2]) & COUNT_MASK;
            for (;;) {
                uint32_t seen = load(w);
                if (((seen - target) & COUNT_MASK) < COUNT_HALF) break;
                if (load(p->words + FL_ABORT_WORD / 4) == k + 1u) {
                    c->position = -1;
                    return 1;
                }
                *c->running = FL_REC_WAIT;
                *c->busy = 0;
                futex(w, FUTEX_WAIT, seen, &limit, NULL, 0);
                *c->busy = 1;
            }
        }
        *c->running = FL_REC_SET;
        for (j = 0; j < op->n; j++) {
            double v = op->gains[j] * p->values[op->slots[j]];
            b->buf[j] = v + op->offsets[j];
        }
        if ((rc = set_block(c, op->block, FL_REC_SET)) != 0) return (int)rc;
    }
    return 0;
}

/* One plain frame (payload [p, end)): Host.serve's bookkeeping, Host._batch's records, the reply, Part.finish.
 * 0, or FL_FAILED / FL_MISMATCH (the frame stopped at that record; Python raises its error and answers). */
static int run_frame(fl_ctx *c, const char *p, const char *end) {
    static const char aborted[HEADER + 1] = {0, 1, 0, 0, 0, 2};  /* protocol.ABORTED */
    fl_part *part;
    uint32_t k;
    int rc = 0;
    *c->running = 0;
    *c->at = -1;
    c->position = -1;
    *c->started += 1;
    *c->busy = 1;
    c->frames += 1;
    c->part = (int64_t)u32(p + 1);
    part = &c->parts[c->part];
    *c->running = FL_REC_JOIN;
    c->k = k = u32(p + RECORD);
    p += RECORD + 4;
    while (p < end && rc == 0) {
        int kind = p[0];
        uint32_t arg = u32(p + 1);
        p += RECORD;
        *c->running = kind;
        if (kind == FL_REC_SET) {
            fl_block *b = &c->blocks[arg];
            *c->at = c->index;
            memcpy(b->buf, p, 8 * (size_t)b->n);
            p += 8 * b->n;
            rc = set_block(c, arg, FL_REC_SET);
        } else if (kind == FL_REC_CHECK) {
            fl_block *b = &c->blocks[arg];
            *c->at = c->index;
            rc = get_block(c, arg, FL_REC_CHECK);
            if (rc == 0 && b->n > 0 && memcmp(b->buf, p, 8 * (size_t)b->n) != 0) {
                c->kind = FL_REC_CHECK;
                c->block = arg;
                rc = FL_MISMATCH;
            }
            c->taken = p - c->buf;
            p += 8 * b->n;
        } else if (kind == FL_REC_STEP) {
            double t, h;
            int64_t before = *c->errors;
            int st;
            memcpy(&t, p, 8);
            memcpy(&h, p + 8, 8);
            p += 16;
            *c->at = c->index;
            c->steps += 1;
            st = ((step_fn)c->do_step)(c->component, t, h, 1);
            if (st > 1 || *c->errors > before) {
                c->t = t;
                rc = failed(c, FL_REC_STEP, -1, st, before);
            } else {
                c->time = t + h;
            }
        } else {  /* FL_REC_PART, the last (plain) */
            int r = run_part(c, part, k);
            if (r == FL_FAILED) {
                rc = r;
            } else {
                c->parked = c->part;
                *c->running = 0;
                *c->busy = 0;
                /* an aborted part's reply on the pipe; an ended one's in memory: its quiet word, then (Part.finish)
                 * the done word, then 1 more on the counter (the last part wakes the master) */
                if (r && write_all((int)c->reply, aborted, HEADER + 1)) return FL_IO_ERROR;
                if (!r) __atomic_store_n(part->words + part->mine + 2, k + 1u, __ATOMIC_RELEASE);
                __atomic_store_n(part->words + part->mine + 1, k + 1u, __ATOMIC_RELEASE);
                futex(part->words + FL_DUMMY_WORD / 4, FUTEX_WAKE_OP, 0, (const struct timespec *)(intptr_t)ALL,
                      part->words + FL_COUNTER_WORD / 4,
                      FUTEX_OP(FUTEX_OP_ADD, 1, FUTEX_OP_CMP_EQ, (uint32_t)(part->units - 1) & 0xFFF));
            }
        }
    }
    return rc;
}

/* Serve frames until one needs Python (FL_HANDBACK: nothing of it run; its bytes, and any after, in buf) or a
 * record fails (FL_FAILED, FL_MISMATCH: buf holds the bytes after the frame, c->taken the offset of a check's
 * values, which the failed frame's bytes still hold until Python takes them; FL_IO_ERROR: errno). */
int64_t fl_serve(fl_ctx *c) {
    for (;;) {
        uint32_t n;
        int rc;
        if (c->len >= HEADER && c->len >= HEADER + (int64_t)(n = u32(c->buf + 1))) {
            const char *payload = c->buf + HEADER;
            if (c->buf[0] != FL_OP_BATCH || !plain(c, payload, payload + n)) return FL_HANDBACK;
            rc = run_frame(c, payload, payload + n);
            if (rc != 0) return rc;  /* Python takes the frame's bytes (a check's values) and those after */
            c->len -= HEADER + n;
            memmove(c->buf, c->buf + HEADER + n, (size_t)c->len);
            continue;
        }
        if (c->len == 0) sleep_parked(c);
        if (c->len >= c->cap) return FL_HANDBACK;  /* a frame larger than the buffer */
        for (;;) {
            ssize_t r = read((int)c->cmd, c->buf + c->len, (size_t)(c->cap - c->len));
            if (r > 0) {
                c->len += r;
                break;
            }
            if (r < 0 && errno == EINTR) continue;
            if (r < 0) return FL_IO_ERROR;
            return FL_HANDBACK;  /* the pipe closed: Python's read sees it too */
        }
    }
}
