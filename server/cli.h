#pragma once
namespace reorient::cli {
/// The whole `reorient` command line; returns the process exit status.
int main(int argc, char** argv);
}  // namespace reorient::cli
