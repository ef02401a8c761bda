// Preloaded (LD_PRELOAD) into a program under test: a forked child that allocates before it
// execs exits at once with status 97 and says so on stderr. Between fork and exec the child of
// a threaded process may call only async-signal-safe functions: an allocator lock that another
// thread held at the fork is never released in the child, whose malloc then waits forever.
// glibc's malloc avoids it (its fork takes the arena locks); ASan's allocator promises nothing,
// and an actor `fdp_ctl add-component` forked under ASan once never started.
#define _GNU_SOURCE
#include <errno.h>
#include <pthread.h>
#include <stddef.h>
#include <unistd.h>

extern void* __libc_malloc(size_t);
extern void* __libc_calloc(size_t, size_t);
extern void* __libc_realloc(void*, size_t);
extern void* __libc_memalign(size_t, size_t);

static volatile int forked_child;  // a fresh image (after exec) starts at 0 again

static void in_child(void) { forked_child = 1; }

__attribute__((constructor)) static void watch_forks(void) { pthread_atfork(NULL, NULL, in_child); }

static void refuse(void) {
  static const char msg[] = "alloc_after_fork: allocated between fork and exec\n";
  ssize_t w = write(2, msg, sizeof msg - 1);
  (void)w;
  _exit(97);
}

void* malloc(size_t n) {
  if (forked_child) refuse();
  return __libc_malloc(n);
}

void* calloc(size_t n, size_t size) {
  if (forked_child) refuse();
  return __libc_calloc(n, size);
}

void* realloc(void* p, size_t n) {
  if (forked_child) refuse();
  return __libc_realloc(p, n);
}

int posix_memalign(void** out, size_t alignment, size_t n) {
  if (forked_child) refuse();
  void* p = __libc_memalign(alignment, n);
  if (!p) return ENOMEM;
  *out = p;
  return 0;
}

void* aligned_alloc(size_t alignment, size_t n) {
  if (forked_child) refuse();
  return __libc_memalign(alignment, n);
}
