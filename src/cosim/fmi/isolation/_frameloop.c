/* _frameloop.c - the frame loop of an FMI 2.0 worker (header _frameloop.h; docs/isolation.md).
 *
 * The same records, FMI calls and futex words as the worker's Python loop (worker.py: Host.serve, Host._batch,
 * Host.exchange, Part.run, Part.sleep, Part.finish), in the same order with the same doubles (a part that ended
 * answers in its quiet word, protocol.UNIT_WORDS, instead of a reply frame; a stopped one writes its reply; a shared
 * worker's exchange is a part without waits, answered on the pipe as Python does): a set op's values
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

/* 1 when payload [p, end) is a frame of an exchange this loop runs: a join of one of its parts (a worker per
 * unit) or nothing (a shared worker), queued sets, checks and steps of its units, the part or the exchange last. */
static int plain(const fl_ctx *c, const char *p, const char *end) {
    uint32_t part = 0;
    int joined = end - p >= RECORD + 4 && p[0] == FL_REC_JOIN;
    if (joined) {
        part = u32(p + 1);
        if (part >= (uint32_t)c->nparts) return 0;
        p += RECORD + 4;
    }
    while (end - p >= RECORD) {
        int kind = p[0];
        uint32_t arg = u32(p + 1);
        p += RECORD;
        if (kind == FL_REC_PART) return joined && arg == part && p == end;
        if (kind == FL_REC_EXCHANGE) return !joined && arg < (uint32_t)c->nplans && c->plans[arg].nops >= 0 && p == end;
        if (kind == FL_REC_SET || kind == FL_REC_CHECK) {
            if (arg >= (uint32_t)c->nblocks || c->blocks[arg].n < 0 || end - p < 8 * c->blocks[arg].n) return 0;
            p += 8 * c->blocks[arg].n;
        } else if (kind == FL_REC_STEP) {
            if (arg >= (uint32_t)c->nunits || end - p < 16) return 0;
            p += 16;
        } else {
            return 0;
        }
    }
    return 0;
}

/* A failed FMI call of unit u (status above fmi2Warning, or an error logged during it): its record for Python. */
static int failed(fl_ctx *c, int64_t u, int64_t kind, int64_t block, int64_t status, int64_t before) {
    c->unit = u;
    c->kind = kind;
    c->block = block;
    c->status = status;
    c->before = before;
    return FL_FAILED;
}

static int set_block(fl_ctx *c, int64_t h, int64_t kind) {
    fl_block *b = &c->blocks[h];
    fl_unit *u = &c->units[b->unit];
    int64_t before = *u->errors;
    int st;
    if (b->n == 0) return 0;
    st = ((set_fn)b->set)(u->component, b->vr, (size_t)b->n, b->buf);
    return st > 1 || *u->errors > before ? failed(c, b->unit, kind, h, st, before) : 0;
}

static int get_block(fl_ctx *c, int64_t h, int64_t kind) {
    fl_block *b = &c->blocks[h];
    fl_unit *u = &c->units[b->unit];
    int64_t before = *u->errors;
    int st;
    if (b->n == 0) return 0;
    st = ((get_fn)b->get)(u->component, b->vr, (size_t)b->n, b->buf);
    return st > 1 || *u->errors > before ? failed(c, b->unit, kind, h, st, before) : 0;
}

/* Part.run (and Host.exchange: a part without waits): 0, 1 (stopped: another unit's part failed), or FL_FAILED. */
static int run_part(fl_ctx *c, fl_part *p, uint32_t k) {
    static const struct timespec limit = {0, 50000000};  /* worker.PART_WAIT */
    int64_t i, j, rc;
    for (i = 0; i < p->nops; i++) {
        fl_op *op = &p->ops[i];
        fl_block *b = &c->blocks[op->block];
        c->position = op->position;
        if (op->at >= 0) *c->at = op->at;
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

/* A step record of unit arg (Unit.do_step): 0, or FL_FAILED. */
static int step(fl_ctx *c, uint32_t arg, const char *p) {
    fl_unit *u = &c->units[arg];
    double t, h;
    int64_t before = *u->errors;
    int st;
    memcpy(&t, p, 8);
    memcpy(&h, p + 8, 8);
    *c->at = arg;
    u->steps += 1;
    st = ((step_fn)u->do_step)(u->component, t, h, 1);
    if (st > 1 || *u->errors > before) {
        c->t = t;
        return failed(c, arg, FL_REC_STEP, -1, st, before);
    }
    u->time = t + h;
    return 0;
}

/* The end of a part (Part.run's result r, 0 or 1): the reply of a stopped one on the pipe, an ended one's in memory
 * (its quiet word), then (Part.finish) the done word and 1 more on the counter (the last part wakes the master). */
static int finish_part(fl_ctx *c, fl_part *part, uint32_t k, int r) {
    static const char aborted[HEADER + 1] = {0, 1, 0, 0, 0, 2};  /* protocol.ABORTED */
    c->parked = c->part;
    *c->running = 0;
    *c->busy = 0;
    if (r && write_all((int)c->reply, aborted, HEADER + 1)) return FL_IO_ERROR;
    if (!r) __atomic_store_n(part->words + part->mine + 2, k + 1u, __ATOMIC_RELEASE);
    __atomic_store_n(part->words + part->mine + 1, k + 1u, __ATOMIC_RELEASE);
    futex(part->words + FL_DUMMY_WORD / 4, FUTEX_WAKE_OP, 0, (const struct timespec *)(intptr_t)ALL,
          part->words + FL_COUNTER_WORD / 4,
          FUTEX_OP(FUTEX_OP_ADD, 1, FUTEX_OP_CMP_EQ, (uint32_t)(part->units - 1) & 0xFFF));
    return 0;
}

/* Host.serve: the replies of the frames run (each an empty OK) in one write, before the worker waits for more. */
static int flush_replies(fl_ctx *c) {
    static const char ok[HEADER] = {FL_REPLY_OK, 0, 0, 0, 0};
    char out[64 * HEADER];
    while (c->answered > 0) {
        int64_t n = c->answered < 64 ? c->answered : 64, i;
        for (i = 0; i < n; i++) memcpy(out + HEADER * i, ok, HEADER);
        if (write_all((int)c->reply, out, (size_t)(HEADER * n))) return FL_IO_ERROR;
        c->answered -= n;
    }
    return 0;
}

/* One plain frame (payload [p, end)): Host.serve's bookkeeping, Host._batch's records, then Part.finish (a worker
 * per unit) or the reply kept for flush_replies (a shared worker). 0, or FL_FAILED / FL_MISMATCH (the frame stopped
 * at that record; Python raises its error and answers) or FL_IO_ERROR. */
static int run_frame(fl_ctx *c, const char *p, const char *end) {
    fl_part *part = NULL;
    uint32_t k = 0;
    int rc = 0;
    *c->running = 0;
    *c->at = -1;
    c->position = -1;
    *c->started += 1;
    *c->busy = 1;
    c->frames += 1;
    c->part = -1;
    if (p[0] == FL_REC_JOIN) {
        c->part = (int64_t)u32(p + 1);
        part = &c->parts[c->part];
        *c->running = FL_REC_JOIN;
        c->k = k = u32(p + RECORD);
        p += RECORD + 4;
    }
    while (p < end && rc == 0) {
        int kind = p[0];
        uint32_t arg = u32(p + 1);
        p += RECORD;
        *c->running = kind;
        if (kind == FL_REC_SET) {
            fl_block *b = &c->blocks[arg];
            *c->at = b->unit;
            memcpy(b->buf, p, 8 * (size_t)b->n);
            p += 8 * b->n;
            rc = set_block(c, arg, FL_REC_SET);
        } else if (kind == FL_REC_CHECK) {
            fl_block *b = &c->blocks[arg];
            *c->at = b->unit;
            rc = get_block(c, arg, FL_REC_CHECK);
            if (rc == 0 && b->n > 0 && memcmp(b->buf, p, 8 * (size_t)b->n) != 0) {
                c->unit = b->unit;
                c->kind = FL_REC_CHECK;
                c->block = arg;
                rc = FL_MISMATCH;
            }
            c->taken = p - c->buf;
            p += 8 * b->n;
        } else if (kind == FL_REC_STEP) {
            rc = step(c, arg, p);
            p += 16;
        } else if (kind == FL_REC_EXCHANGE) {  /* the last (plain): Host.exchange */
            rc = run_part(c, &c->plans[arg], 0);
            if (rc == 0) {
                *c->running = 0;
                *c->busy = 0;
                c->answered += 1;
            }
        } else {  /* FL_REC_PART, the last (plain) */
            int r = run_part(c, part, k);
            rc = r == FL_FAILED ? r : finish_part(c, part, k, r);
        }
    }
    return rc;
}

/* protocol.poll_readable: poll the command pipe for up to c->spin s (the read that follows only comes later). */
static void spin(const fl_ctx *c) {
    struct pollfd fd = {(int)c->cmd, POLLIN, 0};
    struct timespec now, end;
    clock_gettime(CLOCK_MONOTONIC, &end);
    end.tv_sec += (time_t)c->spin;
    end.tv_nsec += (long)((c->spin - (double)(time_t)c->spin) * 1e9);
    if (end.tv_nsec >= 1000000000L) {
        end.tv_sec += 1;
        end.tv_nsec -= 1000000000L;
    }
    for (;;) {
        if (poll(&fd, 1, 0) > 0) return;
        clock_gettime(CLOCK_MONOTONIC, &now);
        if (now.tv_sec > end.tv_sec || (now.tv_sec == end.tv_sec && now.tv_nsec >= end.tv_nsec)) return;
    }
}

/* The frames before one that stops the loop: their replies written (the Python loop writes its own after). */
static int64_t stop(fl_ctx *c, int64_t rc) {
    return flush_replies(c) ? FL_IO_ERROR : rc;
}

/* Serve frames until one needs Python (FL_HANDBACK: nothing of it run; its bytes, and any after, in buf) or a
 * record fails (FL_FAILED, FL_MISMATCH: buf holds the bytes after the frame, c->taken the offset of a check's
 * values, which the failed frame's bytes still hold until Python takes them; FL_IO_ERROR: errno). The replies of
 * the frames run are written before it returns. */
int64_t fl_serve(fl_ctx *c) {
    int64_t u;
    for (u = 0; u < c->nunits; u++) {
        c->units[u].steps = 0;
        c->units[u].time = __builtin_nan("");
    }
    for (;;) {
        uint32_t n;
        int rc;
        if (c->len >= HEADER && c->len >= HEADER + (int64_t)(n = u32(c->buf + 1))) {
            const char *payload = c->buf + HEADER;
            if (c->buf[0] != FL_OP_BATCH || !plain(c, payload, payload + n)) return stop(c, FL_HANDBACK);
            rc = run_frame(c, payload, payload + n);
            if (rc != 0) return stop(c, rc);  /* Python takes the frame's bytes (a check's values) and those after */
            c->len -= HEADER + n;
            memmove(c->buf, c->buf + HEADER + n, (size_t)c->len);
            continue;
        }
        if (flush_replies(c)) return FL_IO_ERROR;
        if (c->parked >= 0 && c->len == 0) sleep_parked(c);
        if (c->parked < 0 && c->spin > 0) spin(c);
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
