/* A compact reference event-driven MD for elastic hard disks in a periodic square box: the
 * standard algorithm, written to be fast, as the 2D peer of bench/bench_md_vs_edmd_whole.py
 * (no public 2D code of EDMD's standing was found; EDMD itself is 3D only).
 *
 *   - cell lists, cells at least one diameter wide (at least 3 per side), doubly linked so a
 *     cell crossing moves a particle in O(1);
 *   - one event per particle (Smallenburg, Eur. Phys. J. E 45, 22 (2022)): its earliest
 *     predicted collision, with the partner's collision counter at prediction time (a
 *     collision whose partner has collided since is stale: the particle re-predicts), and its
 *     next cell crossing; the key is the earlier of the two;
 *   - lazy clocks: a particle's position is brought up to date only at its own events (every
 *     prediction is made at the current time, the partners' positions extrapolated to it);
 *   - a cell crossing scans only the newly adjacent layer of 3 cells, keeping the stored
 *     collision (it stays valid or is caught as stale by the counter);
 *   - an indexed binary heap of the N keys (one per particle);
 *   - the pair test rejects receding pairs (b = r·v >= 0) and negative discriminants before
 *     the square root.
 *
 * Input: init.dsk in the working directory: "N\nL\n" then N lines "x y" (diameter 1, mass 1).
 * Velocities: Maxwellian at kT = 1 from a fixed seed, zero total momentum, rescaled so that the
 * kinetic energy is exactly N kT. Usage: ./edmd2d WARMUP COUNT  (pair collisions; the COUNT
 * after WARMUP are timed with the process CPU clock). Prints
 *   BENCH n N collisions C events E simtime T timed_cpu S setup_cpu S0
 * Compile: cc -O3 -march=native -o edmd2d edmd2d_reference.c -lm
 */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

typedef struct {
    double x, y, vx, vy, t;    /* position at the particle's own time t, velocity */
    double tcol, tcross;       /* predicted collision and cell crossing (absolute times) */
    int partner, cross;        /* collision partner (-1 none); crossing direction 0..3 */
    unsigned pcount, count;    /* partner's counter at prediction; own collision counter */
    int cx, cy, next, prev;    /* cell coordinates and the cell's doubly linked list */
} Particle;

static Particle *P;
static int N, NC;              /* particles, cells per side */
static double L, CL, HALF;     /* box side, cell side, L/2 */
static int *head, *heap, *where;

static double now_cpu(void) {
    struct timespec ts;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

static inline double key(int i) { return P[i].tcol < P[i].tcross ? P[i].tcol : P[i].tcross; }

static inline void heap_swap(int a, int b) {
    int pa = heap[a], pb = heap[b];
    heap[a] = pb; heap[b] = pa; where[pb] = a; where[pa] = b;
}
static void sift_up(int k) {
    while (k > 0) {
        int parent = (k - 1) >> 1;
        if (key(heap[parent]) <= key(heap[k])) break;
        heap_swap(k, parent); k = parent;
    }
}
static void sift_down(int k) {
    for (;;) {
        int l = 2 * k + 1, r = l + 1, m = k;
        if (l < N && key(heap[l]) < key(heap[m])) m = l;
        if (r < N && key(heap[r]) < key(heap[m])) m = r;
        if (m == k) break;
        heap_swap(k, m); k = m;
    }
}
static inline void heap_update(int i) { sift_up(where[i]); sift_down(where[i]); }

static inline void cell_remove(int i) {
    Particle *p = &P[i];
    if (p->prev >= 0) P[p->prev].next = p->next; else head[p->cx + NC * p->cy] = p->next;
    if (p->next >= 0) P[p->next].prev = p->prev;
}
static inline void cell_insert(int i) {
    Particle *p = &P[i];
    int c = p->cx + NC * p->cy;
    p->prev = -1; p->next = head[c];
    if (head[c] >= 0) P[head[c]].prev = i;
    head[c] = i;
}

/* The next cell crossing of i (its clock is at time t). */
static void predict_crossing(int i) {
    Particle *p = &P[i];
    double tx = INFINITY, ty = INFINITY;
    int dx = 0, dy = 2;
    if (p->vx > 0) tx = ((p->cx + 1) * CL - p->x) / p->vx;
    else if (p->vx < 0) { tx = (p->cx * CL - p->x) / p->vx; dx = 1; }
    if (p->vy > 0) ty = ((p->cy + 1) * CL - p->y) / p->vy;
    else if (p->vy < 0) { ty = (p->cy * CL - p->y) / p->vy; dy = 3; }
    if (tx < ty) { p->tcross = p->t + tx; p->cross = dx; }
    else { p->tcross = p->t + ty; p->cross = dy; }
}

/* Collisions of i (clock at its time t) with the particles of cell (cx, cy); keeps the earliest. */
static void scan_cell(int i, int cx, int cy) {
    Particle *p = &P[i];
    cx = (cx + NC) % NC; cy = (cy + NC) % NC;
    for (int j = head[cx + NC * cy]; j >= 0; j = P[j].next) {
        if (j == i) continue;
        const Particle *q = &P[j];
        double dt = p->t - q->t;
        double rx = p->x - (q->x + q->vx * dt), ry = p->y - (q->y + q->vy * dt);
        if (rx > HALF) rx -= L; else if (rx < -HALF) rx += L;
        if (ry > HALF) ry -= L; else if (ry < -HALF) ry += L;
        double vx = p->vx - q->vx, vy = p->vy - q->vy;
        double b = rx * vx + ry * vy;
        if (b >= 0) continue;
        double v2 = vx * vx + vy * vy, r2 = rx * rx + ry * ry;
        double disc = b * b - v2 * (r2 - 1.0);
        if (disc <= 0) continue;
        double tc = (r2 - 1.0) / (-b + sqrt(disc));   /* the earlier root, without cancellation */
        if (tc < 0) tc = 0;
        if (p->t + tc < p->tcol) { p->tcol = p->t + tc; p->partner = j; p->pcount = q->count; }
    }
}

static void predict_all_cells(int i) {
    P[i].tcol = INFINITY; P[i].partner = -1;
    for (int a = -1; a <= 1; a++)
        for (int b = -1; b <= 1; b++) scan_cell(i, P[i].cx + a, P[i].cy + b);
    predict_crossing(i);
}

static inline void advance(int i, double t) {
    Particle *p = &P[i];
    double dt = t - p->t;
    p->x += p->vx * dt; p->y += p->vy * dt; p->t = t;
}

int main(int argc, char **argv) {
    if (argc != 3) { fprintf(stderr, "usage: %s WARMUP COUNT\n", argv[0]); return 2; }
    long long warmup = atoll(argv[1]), count = atoll(argv[2]);
    double start_cpu = now_cpu();
    FILE *f = fopen("init.dsk", "r");
    if (!f || fscanf(f, "%d %lf", &N, &L) != 2 || N < 2) { fprintf(stderr, "init.dsk: unreadable\n"); return 2; }
    P = calloc(N, sizeof *P); heap = malloc(N * sizeof *heap); where = malloc(N * sizeof *where);
    for (int i = 0; i < N; i++)
        if (fscanf(f, "%lf %lf", &P[i].x, &P[i].y) != 2) { fprintf(stderr, "init.dsk: line %d\n", i + 3); return 2; }
    fclose(f);
    NC = (int)floor(L / (1.0 + 1e-9));
    if (NC < 3) { fprintf(stderr, "box too small for 3 cells\n"); return 2; }
    CL = L / NC; HALF = 0.5 * L;
    head = malloc((size_t)NC * NC * sizeof *head);
    for (int c = 0; c < NC * NC; c++) head[c] = -1;
    /* Maxwellian velocities (xorshift64* + Box–Muller), zero momentum, kinetic energy N kT. */
    uint64_t s = 0x9E3779B97F4A7C15ull;
    double mx = 0, my = 0, e = 0;
    for (int i = 0; i < N; i++) {
        double g[2];
        s ^= s >> 12; s ^= s << 25; s ^= s >> 27; double u1 = ((s * 2685821657736338717ull) >> 11) * 0x1.0p-53;
        s ^= s >> 12; s ^= s << 25; s ^= s >> 27; double u2 = ((s * 2685821657736338717ull) >> 11) * 0x1.0p-53;
        double radius = sqrt(-2.0 * log(1.0 - u1));
        g[0] = radius * cos(2 * M_PI * u2); g[1] = radius * sin(2 * M_PI * u2);
        P[i].vx = g[0]; P[i].vy = g[1]; mx += g[0]; my += g[1];
    }
    for (int i = 0; i < N; i++) { P[i].vx -= mx / N; P[i].vy -= my / N; e += P[i].vx * P[i].vx + P[i].vy * P[i].vy; }
    double scale = sqrt(2.0 * N / e);
    for (int i = 0; i < N; i++) {
        Particle *p = &P[i];
        p->vx *= scale; p->vy *= scale;
        p->x -= L * floor(p->x / L); p->y -= L * floor(p->y / L);
        p->cx = (int)(p->x / CL); p->cy = (int)(p->y / CL);
        if (p->cx >= NC) p->cx = NC - 1;
        if (p->cy >= NC) p->cy = NC - 1;
        cell_insert(i);
    }
    for (int i = 0; i < N; i++) predict_all_cells(i);
    for (int i = 0; i < N; i++) { heap[i] = i; where[i] = i; }
    for (int k = N / 2 - 1; k >= 0; k--) sift_down(k);

    long long collisions = 0, events = 0, timed_events = 0;
    double timed_start = 0, sim_start = 0, setup_cpu = 0, t = 0;
    int timing = 0;
    for (;;) {
        if (!timing && collisions >= warmup) {
            timing = 1; setup_cpu = now_cpu() - start_cpu; timed_start = now_cpu(); sim_start = t; timed_events = events;
        }
        if (timing && collisions >= warmup + count) break;
        int i = heap[0];
        Particle *p = &P[i];
        events++;
        if (p->tcross <= p->tcol) {   /* cell crossing: move to the next cell, scan its new layer */
            t = p->tcross;
            advance(i, t);
            cell_remove(i);
            int d = p->cross, step = (d & 1) ? -1 : 1;
            if (d < 2) {
                p->cx = (p->cx + step + NC) % NC;
                if (p->cx == 0 && step > 0) p->x -= L;       /* wrapped through the box edge */
                if (p->cx == NC - 1 && step < 0) p->x += L;
                if (step > 0) p->x = fmax(p->x, p->cx * CL); else p->x = fmin(p->x, (p->cx + 1) * CL);
            } else {
                p->cy = (p->cy + step + NC) % NC;
                if (p->cy == 0 && step > 0) p->y -= L;
                if (p->cy == NC - 1 && step < 0) p->y += L;
                if (step > 0) p->y = fmax(p->y, p->cy * CL); else p->y = fmin(p->y, (p->cy + 1) * CL);
            }
            cell_insert(i);
            if (p->partner >= 0 && P[p->partner].count != p->pcount) {
                predict_all_cells(i);   /* stale: the runner-up among the old neighbours is not kept */
            } else {
                if (d < 2) for (int b = -1; b <= 1; b++) scan_cell(i, p->cx + step, p->cy + b);
                else for (int a = -1; a <= 1; a++) scan_cell(i, p->cx + a, p->cy + step);
                predict_crossing(i);
            }
            heap_update(i);
            continue;
        }
        int j = p->partner;
        if (P[j].count != p->pcount) {   /* stale: the partner collided since */
            t = p->tcol;
            advance(i, t);
            predict_all_cells(i);
            heap_update(i);
            continue;
        }
        t = p->tcol;
        advance(i, t); advance(j, t);
        Particle *q = &P[j];
        double rx = p->x - q->x, ry = p->y - q->y;
        if (rx > HALF) rx -= L; else if (rx < -HALF) rx += L;
        if (ry > HALF) ry -= L; else if (ry < -HALF) ry += L;
        double b = rx * (p->vx - q->vx) + ry * (p->vy - q->vy);
        double f = b / (rx * rx + ry * ry);
        p->vx -= f * rx; p->vy -= f * ry; q->vx += f * rx; q->vy += f * ry;
        p->count++; q->count++;
        collisions++;
        predict_all_cells(i); heap_update(i);
        predict_all_cells(j); heap_update(j);
    }
    double timed = now_cpu() - timed_start;
    printf("BENCH n %d collisions %lld events %lld simtime %.17g timed_cpu %.9g setup_cpu %.9g\n", N, collisions - warmup,
           events - timed_events, t - sim_start, timed, setup_cpu);
    return 0;
}
