/* pose_printer: prints planepose poses from LCM, one line each, with the C types of the
 * planepose package (libplanepose_lcmtypes_c, <planepose_pose_t.h>):
 *
 *   utime_us seq status x_mm y_mm z_mm alpha_deg beta_deg gamma_deg
 *
 * An INVALID pose carries NaN (never an identity pose); a DEGRADED one its best estimate, and
 * the status says so: check it before using the numbers.
 *
 *   pose_printer [--url URL] [--count N]     (N poses, then exit; 0: until SIGINT/SIGTERM)
 */
#include <lcm/lcm.h>
#include <planepose_pose_t.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static volatile sig_atomic_t g_stop = 0;
static void on_signal(int sig) {
  (void)sig;
  g_stop = 1;
}

static long g_seen = 0;

static const char* status_name(int8_t s) {
  switch (s) {
    case PLANEPOSE_POSE_T_OK:
      return "OK";
    case PLANEPOSE_POSE_T_DEGRADED:
      return "DEGRADED";
    default:
      return "INVALID";
  }
}

static void on_pose(const lcm_recv_buf_t* rbuf, const char* channel, const planepose_pose_t* m,
                    void* user) {
  (void)rbuf;
  (void)channel;
  (void)user;
  printf("%lld %lld %s %.4f %.4f %.4f %.5f %.5f %.5f\n", (long long)m->utime, (long long)m->seq,
         status_name(m->status), m->position_mm[0], m->position_mm[1], m->position_mm[2],
         m->euler_deg[0], m->euler_deg[1], m->euler_deg[2]);
  ++g_seen;
}

int main(int argc, char** argv) {
  const char* url = NULL;
  long count = 0;
  for (int i = 1; i < argc; ++i) {
    if (i + 1 < argc && strcmp(argv[i], "--url") == 0) {
      url = argv[++i];
    } else if (i + 1 < argc && strcmp(argv[i], "--count") == 0) {
      char* end = NULL;
      count = strtol(argv[++i], &end, 10);
      if (*end != '\0' || count < 0) {
        fprintf(stderr, "pose_printer: --count: expected a number >= 0, found '%s'\n", argv[i]);
        return 2;
      }
    } else {
      fprintf(stderr, "usage: pose_printer [--url URL] [--count N]\n");
      return 2;
    }
  }
  lcm_t* lcm = lcm_create(url);
  if (!lcm) {
    fprintf(stderr, "pose_printer: cannot open LCM at '%s'\n", url ? url : "(default)");
    return 1;
  }
  signal(SIGINT, on_signal);
  signal(SIGTERM, on_signal);
  setvbuf(stdout, NULL, _IOLBF, 0);
  printf("# utime_us seq status x_mm y_mm z_mm alpha_deg beta_deg gamma_deg\n");
  planepose_pose_t_subscription_t* sub =
      planepose_pose_t_subscribe(lcm, "PLANEPOSE_POSE", on_pose, NULL);
  while (!g_stop && (count == 0 || g_seen < count)) lcm_handle_timeout(lcm, 100);
  planepose_pose_t_unsubscribe(lcm, sub);
  lcm_destroy(lcm);
  return 0;
}
