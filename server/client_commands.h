// `reorient submit | status | watch | cancel`: the command-line client of a running server.
#pragma once

namespace reorient::cli {

int cmd_submit(int argc, char** argv);
int cmd_status(int argc, char** argv);
int cmd_watch(int argc, char** argv);
int cmd_cancel(int argc, char** argv);

}  // namespace reorient::cli
