// header_check.cpp: arcgen.h from C++17 (-Wall -Wextra -Werror -pedantic), the way a
// ros2_control plugin would hold the controller: a std::unique_ptr with arcgen_controller_free
// as the deleter, std::vector buffers sized by arcgen_controller_dof, the status compared with
// the enum's constants. capi/check.sh compiles, links and runs it.

#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "arcgen.h"

namespace {

struct ControllerDeleter {
    void operator()(arcgen_controller *c) const noexcept { arcgen_controller_free(c); }
};
using Controller = std::unique_ptr<arcgen_controller, ControllerDeleter>;

bool fail(const char *what) {
    std::fprintf(stderr, "header_check: FAIL: %s (%s)\n", what, arcgen_last_error());
    return false;
}

bool run() {
    if (arcgen_robot_count() == 0 || arcgen_robot_name(0) == nullptr) return fail("no built-in robot");
    Controller c{arcgen_controller_new_for_period("puma560", 1e-3)};
    if (!c) return fail("arcgen_controller_new_for_period");
    std::size_t n = 0;
    if (arcgen_controller_dof(c.get(), &n) != ARCGEN_OK || n != 6) return fail("arcgen_controller_dof");
    std::vector<double> q(n, 0.1), qd(n, 0.0), qdd(n, 0.0), tau(n), a(ARCGEN_PARAMS_PER_LINK * n);
    if (arcgen_controller_step(c.get(), q.data(), qd.data(), q.data(), qd.data(), qdd.data(), 1e-3, tau.data()) !=
        ARCGEN_OK)
        return fail("arcgen_controller_step");
    if (arcgen_controller_estimates(c.get(), a.data()) != ARCGEN_OK) return fail("arcgen_controller_estimates");
    q[0] = std::nan("");
    const int rc = arcgen_controller_step(c.get(), q.data(), qd.data(), q.data(), qd.data(), qdd.data(), 1e-3, tau.data());
    switch (static_cast<arcgen_status>(rc)) {
        case ARCGEN_ERROR_INVALID_INPUT:
            break;
        case ARCGEN_OK:
        case ARCGEN_ERROR_NULL:
        case ARCGEN_ERROR_UNKNOWN_ROBOT:
        case ARCGEN_ERROR_PANIC:
            return fail("NaN input must be ARCGEN_ERROR_INVALID_INPUT");
    }
    const std::string message = arcgen_last_error();
    if (message.find("q[0]") == std::string::npos) return fail("the message names q[0]");
    std::vector<double> law_in(ARCGEN_LAW_INPUT_PER_JOINT * n, 0.0), law_out(ARCGEN_LAW_OUTPUT_PER_JOINT * n);
    if (arcgen_law("puma560", law_in.data(), law_out.data()) != ARCGEN_OK) return fail("arcgen_law");
    std::printf("header_check: C++ ok (arcgen %s, header %d.%d.%d): %s\n", arcgen_version(), ARCGEN_VERSION_MAJOR,
                ARCGEN_VERSION_MINOR, ARCGEN_VERSION_PATCH, message.c_str());
    return true;
}

}  // namespace

int main() { return run() ? 0 : 1; }
