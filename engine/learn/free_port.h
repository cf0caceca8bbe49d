// A TCP port on the loopback interface that no one listens on now, for a local rendezvous
// (`reorient run --nproc`, `bench train --ranks`, the collective tests). Bound to port 0 and
// released: another process may take it before rank 0 does, which rank 0 then reports.
#pragma once

namespace reorient::learn {

/// RunError when no socket can be bound.
int free_loopback_port();

}  // namespace reorient::learn
