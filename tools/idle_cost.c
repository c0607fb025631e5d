/* What one idle millisecond costs the next piece of work on this machine, with none of the
 * project's code: a pointer chase of HOPS steps through a random cycle over KIB KiB, started
 * at 1 ms slots on CPU 1 under SCHED_FIFO 50, the CPU sleeping until each slot (paced) or
 * polling the clock (spin), against the same work back to back (busy). Prints p50/p90/p99 of
 * the work [µs]. docs/performance.md, "One idle millisecond".
 *
 *   gcc -O2 -Wall -o /tmp/idle_cost tools/idle_cost.c
 *   /tmp/idle_cost SECONDS paced|spin|busy HOPS KIB      e.g. /tmp/idle_cost 5 paced 8000 256
 */
#define _GNU_SOURCE
#include <sched.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

static double now(void) {
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return t.tv_sec + t.tv_nsec * 1e-9;
}

static int by_value(const void *a, const void *b) {
  double x = *(const double *)a, y = *(const double *)b;
  return (x > y) - (x < y);
}

int main(int argc, char **argv) {
  if (argc != 5) {
    fprintf(stderr, "usage: %s SECONDS paced|spin|busy HOPS KIB\n", argv[0]);
    return 2;
  }
  int n = atoi(argv[1]) * 1000, hops = atoi(argv[3]);
  int paced = strcmp(argv[2], "busy") != 0, spin = strcmp(argv[2], "spin") == 0;
  size_t m = (size_t)atoi(argv[4]) * 1024 / sizeof(size_t);
  cpu_set_t cpus;
  CPU_ZERO(&cpus);
  CPU_SET(1, &cpus);
  sched_setaffinity(0, sizeof cpus, &cpus);
  struct sched_param prio = {.sched_priority = 50};
  if (sched_setscheduler(0, SCHED_FIFO, &prio) != 0) perror("SCHED_FIFO (running without)");

  /* One random cycle through all m slots: every hop a cache miss unless the set is cached. */
  size_t *chain = malloc(m * sizeof *chain), *order = malloc(m * sizeof *order);
  double *cost = malloc(n * sizeof *cost);
  for (size_t i = 0; i < m; i++) order[i] = i;
  srand(1);
  for (size_t i = m - 1; i > 0; i--) {
    size_t r = (size_t)rand() % (i + 1), t = order[i];
    order[i] = order[r];
    order[r] = t;
  }
  for (size_t i = 0; i < m; i++) chain[order[i]] = order[(i + 1) % m];

  volatile size_t sink = 0;
  struct timespec slot;
  clock_gettime(CLOCK_MONOTONIC, &slot);
  for (int k = 0; k < n; k++) {
    if (paced) {
      slot.tv_nsec += 1000000;
      if (slot.tv_nsec >= 1000000000) {
        slot.tv_nsec -= 1000000000;
        slot.tv_sec++;
      }
      if (spin) {
        double until = slot.tv_sec + slot.tv_nsec * 1e-9;
        while (now() < until) {
        }
      } else {
        clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &slot, NULL);
      }
    }
    double start = now();
    size_t j = 0;
    for (int i = 0; i < hops; i++) j = chain[j];
    sink += j;
    cost[k] = (now() - start) * 1e6;
  }
  qsort(cost, n, sizeof *cost, by_value);
  printf("%s, %d hops over %s KiB: work p50 %.1f p90 %.1f p99 %.1f us\n", argv[2], hops, argv[4],
         cost[n / 2], cost[n * 9 / 10], cost[n * 99 / 100]);
  return 0;
}
