// Logging through spdlog: one stderr logger for the whole program, set up once by the app.
#pragma once

#include <spdlog/spdlog.h>

namespace mocap {

// Sets the level and format of the default logger. `verbosity`: -1 errors only, 0 warnings and
// information (the default), 1 debug, 2 trace.
void SetupLogging(int verbosity);

}  // namespace mocap
