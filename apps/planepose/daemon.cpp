#include "daemon.hpp"

#include <pthread.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <mutex>

namespace planepose::app {

namespace {

std::mutex g_log_mutex;

// True when stderr is the journal stream named by $JOURNAL_STREAM ("device:inode").
bool stderr_is_journal() {
  static const bool journal = [] {
    const char* js = std::getenv("JOURNAL_STREAM");
    if (!js) return false;
    struct stat st {};
    if (fstat(STDERR_FILENO, &st) != 0) return false;
    unsigned long long dev = 0, ino = 0;
    if (std::sscanf(js, "%llu:%llu", &dev, &ino) != 2) return false;
    return static_cast<unsigned long long>(st.st_dev) == dev &&
           static_cast<unsigned long long>(st.st_ino) == ino;
  }();
  return journal;
}

const char* level_name(int level) {
  switch (level) {
    case kError:
      return "error";
    case kWarning:
      return "warning";
    case kNotice:
      return "notice";
    case kInfo:
      return "info";
    default:
      return "debug";
  }
}

}  // namespace

void log_line(int level, const std::string& text) {
  char prefix[64];
  if (stderr_is_journal()) {
    std::snprintf(prefix, sizeof prefix, "<%d>", level);
  } else {
    timespec ts{};
    clock_gettime(CLOCK_REALTIME, &ts);
    tm utc{};
    gmtime_r(&ts.tv_sec, &utc);
    char when[32];
    std::strftime(when, sizeof when, "%Y-%m-%dT%H:%M:%S", &utc);
    std::snprintf(prefix, sizeof prefix, "%s.%03ldZ %s: ", when, ts.tv_nsec / 1'000'000,
                  level_name(level));
  }
  std::lock_guard<std::mutex> lock(g_log_mutex);
  std::fprintf(stderr, "%s%s\n", prefix, text.c_str());
  std::fflush(stderr);
}

bool notify_service_manager(const std::string& state) {
  const char* path = std::getenv("NOTIFY_SOCKET");
  if (!path || !*path) return false;
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  const size_t len = std::strlen(path);
  if (len >= sizeof addr.sun_path) return false;
  std::memcpy(addr.sun_path, path, len);
  if (addr.sun_path[0] == '@') addr.sun_path[0] = '\0';  // abstract namespace
  const int fd = socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  if (fd < 0) return false;
  const socklen_t alen = static_cast<socklen_t>(offsetof(sockaddr_un, sun_path) + len);
  const ssize_t n = sendto(fd, state.data(), state.size(), MSG_NOSIGNAL,
                           reinterpret_cast<const sockaddr*>(&addr), alen);
  close(fd);
  return n == static_cast<ssize_t>(state.size());
}

int64_t watchdog_interval_us() {
  const char* usec = std::getenv("WATCHDOG_USEC");
  if (!usec) return 0;
  if (const char* pid = std::getenv("WATCHDOG_PID"); pid && std::atol(pid) != getpid()) return 0;
  return std::atoll(usec);
}

sigset_t block_daemon_signals() {
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGINT);
  sigaddset(&set, SIGTERM);
  sigaddset(&set, SIGHUP);
  pthread_sigmask(SIG_BLOCK, &set, nullptr);
  return set;
}

std::string sighup_log_text() {
  // The configuration is applied once, at start-up (cameras opened with it, the recording's
  // files stamped with it), and the recorder rotates its files by size on its own: there is
  // nothing a hangup could cheaply reload or reopen, so it changes nothing.
  return "run: SIGHUP received: nothing is reloaded (the configuration is read at start-up "
         "only; restart the daemon to apply a changed one); measuring goes on";
}

}  // namespace planepose::app
