// What quadcrld checks of a submitted spec beyond its fields (which parse_request checked):
// the files it names, opened as the client (daemon/common/credentials.hpp) and read no
// further than their first bytes — the job process, running as the client, reads them whole —
// and a plugin task of another user, which a daemon that is not root runs only from its
// --plugin-dir. These block (a file on a slow disk, an open that hangs up to its timeout):
// the server runs them on a thread of their own, never on its loop. Thread-safe: they read
// only their arguments and the file system.
#pragma once

#include <filesystem>
#include <string>

#include "daemon/common/credentials.hpp"
#include "workers/jobs/job_spec.hpp"

namespace quadcrl::daemon {

// The spec to record: `spec` with its task vetted (a plugin of another user, vetted in
// `plugin_dir`, is named by its library's canonical path so that the job loads the file
// vetted). Throws ProtocolError: forbidden (a plugin not from `plugin_dir`), bad_field (a
// resume checkpoint, warm-start demonstrations or hostfile that cannot be read as the
// client, is too large, or is of another task).
workers::JobSpec vetted_spec(const Credentials& peer, const workers::JobSpec& spec, const std::filesystem::path& plugin_dir);

}  // namespace quadcrl::daemon
