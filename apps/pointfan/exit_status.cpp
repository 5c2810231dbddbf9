#include "apps/pointfan/exit_status.h"

#include "pointcloud/progress.h"

#include <new>

namespace pf::cli {

Failure failureOf(const std::exception_ptr& error) {
  try {
    std::rethrow_exception(error);
  } catch (const InputError& e) {
    return {kBadInput, e.what()};
  } catch (const std::bad_alloc&) {
    return {kFailed, kOutOfMemoryMessage};
  } catch (const std::exception& e) {
    // A library's std::invalid_argument is an internal error of ours (we passed it something
    // it refused), not the user's input: exit 1 with its message, so it is not taken for a
    // bad file.
    const std::string what = e.what();
    return {kFailed, what.empty() ? std::string("unknown error") : what};
  } catch (...) {
    return {kFailed, "unknown error (an exception that is not a std::exception)"};
  }
}

}  // namespace pf::cli
