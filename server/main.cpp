#include "server/cli.h"

int main(int argc, char** argv) { return reorient::cli::main(argc, argv); }
