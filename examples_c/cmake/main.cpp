// C++17 use of libconsim, built by examples_c/cmake against the installed CMake package.
#include <consim.h>

#include <array>
#include <cmath>
#include <cstdio>

// Footprint macros are constant expressions in C++ too: size static storage with them.
static_assert(CONSIM_POSTERIOR_FOOTPRINT(5, 512, 256) == CONSIM_POSTERIOR_REFERENCE_FOOTPRINT);

int main() {
    if (consim_abi_version() != CONSIM_ABI_VERSION) return 1;  // header and library match
    alignas(CONSIM_ALIGN) static std::array<unsigned char, CONSIM_RNG_FOOTPRINT> mem;
    consim_rng_t *rng = nullptr;
    if (consim_rng_init(mem.data(), mem.size(), 42, 32, &rng) != CONSIM_STATUS_OK) return 1;
    std::array<float, CONSIM_FEATURES> w{};
    const consim_status_t s = consim_rng_unit_ball(rng, w.data(), w.size());  // prior sample
    if (s != CONSIM_STATUS_OK) {
        std::fprintf(stderr, "%s\n", consim_status_str(s));
        return 1;
    }
    double norm2 = 0.0;
    for (float x : w) norm2 += static_cast<double>(x) * static_cast<double>(x);
    std::printf("|w| = %.4f (a sample of the unit ball)\n", std::sqrt(norm2));
    if (!(norm2 > 0.0 && norm2 <= 1.0)) return 1;
    return consim_rng_deinit(rng) == CONSIM_STATUS_OK ? 0 : 1;
}
