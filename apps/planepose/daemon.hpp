// Daemon conventions of `planepose run`: log lines on stderr with levels and timestamps (or
// sd-daemon level prefixes when stderr is the journal), and the systemd notify protocol
// (READY, WATCHDOG, STOPPING) spoken directly on $NOTIFY_SOCKET, so that no libsystemd is needed.
#pragma once

#include <signal.h>

#include <cstdint>
#include <string>

namespace planepose::app {

// Syslog levels, as the sd-daemon prefixes use them.
enum Level : int { kError = 3, kWarning = 4, kNotice = 5, kInfo = 6, kDebug = 7 };

// One line to stderr, thread-safe: "2026-12-14T23:40:00.123Z info: text", or "<6>text" when
// stderr is connected to the journal ($JOURNAL_STREAM names it), which adds its own time.
void log_line(int level, const std::string& text);

// Sends `state` ("READY=1", "WATCHDOG=1", "STOPPING=1", "STATUS=...") to the service manager
// when $NOTIFY_SOCKET is set; false when not set or the send failed.
bool notify_service_manager(const std::string& state);

// The service manager's watchdog interval ($WATCHDOG_USEC, for this process), 0 when none.
int64_t watchdog_interval_us();

// Blocks SIGINT, SIGTERM and SIGHUP in the calling thread (call it before any thread exists, so
// that every thread inherits the mask) and returns that set, for the daemon's sigtimedwait. The
// first two stop the daemon; SIGHUP, whose default action would kill it (a closed terminal, an
// operator's or a service manager's `kill -HUP` meant as "reload"), is taken and logged.
sigset_t block_daemon_signals();

// The log line for a SIGHUP: what it does (nothing is reloaded) and what to do instead.
std::string sighup_log_text();

}  // namespace planepose::app
