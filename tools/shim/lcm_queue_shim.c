// SPDX-License-Identifier: MIT
// LD_PRELOAD shim for Debian's lcm-logger 1.3.1, which keeps LCM's default 30-message
// subscription queue and therefore drops events at lucid's 20 k msgs/s. It wraps
// lcm_subscribe() and sizes every new subscription's queue (LUCID_LCM_QUEUE_CAPACITY,
// default 1 000 000; 0 = unlimited). scripts/sim loads it into the lcm-logger it starts.
#define _GNU_SOURCE
#include <dlfcn.h>
#include <lcm/lcm.h>
#include <stdio.h>
#include <stdlib.h>

typedef lcm_subscription_t* (*subscribe_fn)(lcm_t*, const char*, lcm_msg_handler_t, void*);

lcm_subscription_t* lcm_subscribe(lcm_t* lcm, const char* channel, lcm_msg_handler_t handler, void* userdata) {
  static subscribe_fn real = NULL;
  if (real == NULL) {
    real = (subscribe_fn)dlsym(RTLD_NEXT, "lcm_subscribe");
    if (real == NULL) {
      fprintf(stderr, "lucid lcm queue shim: lcm_subscribe not found\n");
      abort();
    }
  }
  lcm_subscription_t* sub = real(lcm, channel, handler, userdata);
  if (sub != NULL) {
    const char* env = getenv("LUCID_LCM_QUEUE_CAPACITY");
    const int capacity = env != NULL ? atoi(env) : 1000000;
    lcm_subscription_set_queue_capacity(sub, capacity);
  }
  return sub;
}
