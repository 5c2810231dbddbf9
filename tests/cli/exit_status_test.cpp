// failureOf (apps/pointfan/exit_status.h): only the project's own InputError is bad input
// (exit 2); every other exception, a library's std::invalid_argument included, exits 1 with its
// message.

#include "apps/pointfan/exit_status.h"
#include "pointcloud/progress.h"

#include <gtest/gtest.h>

#include <new>
#include <stdexcept>

namespace pf::test {
namespace {

using cli::failureOf;

template <typename E>
cli::Failure failureOfThrown(const E& e) {
  return failureOf(std::make_exception_ptr(e));
}

TEST(ExitStatus, InputErrorIsBadInputWithItsMessage) {
  const auto f = failureOfThrown(InputError("in.ply: empty file"));
  EXPECT_EQ(f.code, 2);
  EXPECT_EQ(f.message, "in.ply: empty file");
}

TEST(ExitStatus, ALibrarysInvalidArgumentIsAFailureNotBadInput) {
  const auto f = failureOfThrown(std::invalid_argument("stoi"));
  EXPECT_EQ(f.code, 1);
  EXPECT_EQ(f.message, "stoi");
}

TEST(ExitStatus, JobFailedAndOtherExceptionsAreFailures) {
  EXPECT_EQ(failureOfThrown(cli::JobFailed("did not converge")).code, 1);
  EXPECT_EQ(failureOfThrown(cli::JobFailed("did not converge")).message, "did not converge");
  EXPECT_EQ(failureOfThrown(std::runtime_error("disk")).code, 1);
  EXPECT_EQ(failureOfThrown(std::logic_error("CGAL precondition")).message, "CGAL precondition");
}

TEST(ExitStatus, BadAllocIsOutOfMemory) {
  const auto f = failureOfThrown(std::bad_alloc());
  EXPECT_EQ(f.code, 1);
  EXPECT_EQ(f.message, cli::kOutOfMemoryMessage);
}

TEST(ExitStatus, AnythingElseIsAFailure) {
  EXPECT_EQ(failureOf(std::make_exception_ptr(42)).code, 1);
}

TEST(ExitStatus, InterruptsExitWith128PlusTheSignal) {
  EXPECT_EQ(cli::interruptedExitCode(2), cli::kInterrupted);
  EXPECT_EQ(cli::interruptedExitCode(15), 143);
  EXPECT_EQ(cli::interruptedExitCode(1), 129);
}

}  // namespace
}  // namespace pf::test
