// Shared by the tests: a call that must fail with an exception of type E whose message names
// what is wrong.
#pragma once

#include <gtest/gtest.h>

#include <stdexcept>
#include <string>

namespace reorient::testing {

template <class E = std::invalid_argument, class F>
void expect_error(F&& call, const std::string& fragment) {
  try {
    call();
    ADD_FAILURE() << "no error, expected one naming \"" << fragment << "\"";
  } catch (const E& e) {
    EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
  }
}

}  // namespace reorient::testing
