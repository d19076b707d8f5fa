// SPDX-License-Identifier: MIT
// LD_PRELOAD shim for Debian's lcm-logger 1.3.1, which keeps LCM's default 30-message
// subscription queue and therefore drops events at lucid's 20 k msgs/s. It wraps
// lcm_subscribe() and sizes every new subscription's queue (LUCID_LCM_QUEUE_CAPACITY,
// default 1 000 000; 0 = unlimited). scripts/sim loads it into the lcm-logger it starts.
//
// It also wraps setsockopt(): LCM sizes its receive socket with SO_RCVBUF (the URL's
// recv_buf_size, 2 MiB from lucid), which the kernel caps at net.core.rmem_max. The shim asks
// for at least LUCID_LCM_RECV_BUF_BYTES (default 16 MiB: about a second of lucid's 20 k msgs/s)
// with SO_RCVBUFFORCE, which ignores the cap where the process may (CAP_NET_ADMIN, e.g. root),
// and falls back to LCM's own request elsewhere. A logger that a loaded machine stalls then
// loses nothing for about a second instead of for the ~20 ms a 208 KiB default buffer holds.
//
// A test seam: LUCID_LCM_HANDLER_DELAY_US=N makes every delivered message wait N us before its
// handler runs, so a test can make the logger lag behind a burst as a loaded machine does
// (the drain of `lucid record` is tested that way). Unset, handlers are not wrapped.
#define _GNU_SOURCE
#include <dlfcn.h>
#include <errno.h>
#include <lcm/lcm.h>
#include <limits.h>
#include <stdio.h>
#include <stdlib.h>
#include <sys/socket.h>
#include <unistd.h>

/// The receive buffer asked for when LUCID_LCM_RECV_BUF_BYTES is unset.
#define DEFAULT_RECV_BUF_BYTES (16 * 1024 * 1024)
/// The subscription queue when LUCID_LCM_QUEUE_CAPACITY is unset.
#define DEFAULT_QUEUE_CAPACITY 1000000

/// The integer in environment variable `name`, `fallback` when unset; a value that is not a
/// whole number in [0, INT_MAX] stops the process with an error naming the variable and value.
static int env_int(const char* name, int fallback) {
  const char* text = getenv(name);
  if (text == NULL || *text == '\0') return fallback;
  char* end = NULL;
  errno = 0;
  const long value = strtol(text, &end, 10);
  if (errno != 0 || *end != '\0' || value < 0 || value > INT_MAX) {
    fprintf(stderr, "lucid lcm queue shim: %s = '%s' is not a whole number from 0 to %d\n", name, text, INT_MAX);
    exit(2);
  }
  return (int)value;
}

/// The next definition of `name` (libc's, liblcm's); stops the process when there is none.
static void* real_symbol(const char* name) {
  void* symbol = dlsym(RTLD_NEXT, name);
  if (symbol == NULL) {
    fprintf(stderr, "lucid lcm queue shim: %s not found\n", name);
    abort();
  }
  return symbol;
}

typedef int (*setsockopt_fn)(int, int, int, const void*, socklen_t);

int setsockopt(int fd, int level, int optname, const void* optval, socklen_t optlen) {
  static setsockopt_fn real = NULL;
  if (real == NULL) real = (setsockopt_fn)real_symbol("setsockopt");
  if (level == SOL_SOCKET && optname == SO_RCVBUF && optval != NULL && optlen == sizeof(int)) {
    const int floor_bytes = env_int("LUCID_LCM_RECV_BUF_BYTES", DEFAULT_RECV_BUF_BYTES);
    int bytes = *(const int*)optval;
    if (bytes < floor_bytes) bytes = floor_bytes;
    if (real(fd, SOL_SOCKET, SO_RCVBUFFORCE, &bytes, sizeof bytes) == 0) return 0;
  }
  return real(fd, level, optname, optval, optlen);
}

typedef lcm_subscription_t* (*subscribe_fn)(lcm_t*, const char*, lcm_msg_handler_t, void*);

/// The wrapped handler of a delayed subscription; lives as long as the process (a logger
/// subscribes once).
struct delayed_handler {
  lcm_msg_handler_t handler;
  void* userdata;
  useconds_t delay_us;
};

static void run_delayed(const lcm_recv_buf_t* rbuf, const char* channel, void* user) {
  const struct delayed_handler* d = (const struct delayed_handler*)user;
  usleep(d->delay_us);
  d->handler(rbuf, channel, d->userdata);
}

lcm_subscription_t* lcm_subscribe(lcm_t* lcm, const char* channel, lcm_msg_handler_t handler, void* userdata) {
  static subscribe_fn real = NULL;
  if (real == NULL) real = (subscribe_fn)real_symbol("lcm_subscribe");
  const int delay_us = env_int("LUCID_LCM_HANDLER_DELAY_US", 0);
  if (delay_us > 0) {
    struct delayed_handler* d = malloc(sizeof *d);
    if (d == NULL) {
      fprintf(stderr, "lucid lcm queue shim: out of memory\n");
      abort();
    }
    d->handler = handler;
    d->userdata = userdata;
    d->delay_us = (useconds_t)delay_us;
    handler = run_delayed;
    userdata = d;
  }
  lcm_subscription_t* sub = real(lcm, channel, handler, userdata);
  if (sub != NULL) {
    lcm_subscription_set_queue_capacity(sub, env_int("LUCID_LCM_QUEUE_CAPACITY", DEFAULT_QUEUE_CAPACITY));
  }
  return sub;
}
