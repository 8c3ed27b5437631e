// ctl_internal.hpp: small helpers shared by the files of the control library
// (models, path, speed loop, plant, E-SSPC, closed-loop stages). Not part of
// the C API.
#ifndef DBW_CTL_INTERNAL_HPP
#define DBW_CTL_INTERNAL_HPP

#include <cmath>
#include <cstring>
#include <type_traits>

namespace ctl_detail
{

constexpr double kPi = 3.14159265358979323846;
constexpr double kGravity_m_s2 = 9.80665;

inline bool is_fin(double v)
{
    return std::isfinite(v);
}

// The integer a C caller stored in an enum object (a struct field or a by-value
// argument). C lets any int in (a test passes 99); in C++ loading an enum
// outside its value range is undefined (UBSan: "load of value 99, which is not
// a valid value for type 'ctl_loop_controller'"), so validation reads the
// object's bytes as its underlying integer before it compares.
template <typename E> inline long long enum_raw(const E &e)
{
    static_assert(std::is_enum<E>::value, "enum_raw: not an enum");
    std::underlying_type_t<E> v;
    std::memcpy(&v, &e, sizeof v);
    return static_cast<long long>(v);
}

inline double clamp(double v, double lo, double hi)
{
    return v < lo ? lo : (v > hi ? hi : v);
}

// Wrap to (-pi, pi].
inline double wrap_pi(double a)
{
    if (a > -kPi && a <= kPi)
        return a;
    double w = std::fmod(a + kPi, 2.0 * kPi);
    if (w <= 0.0)
        w += 2.0 * kPi;
    return w - kPi;
}

// sin(x)/x and (1 - cos(x))/x, accurate near 0.
inline double sinc(double x)
{
    if (std::fabs(x) < 1e-4)
        return 1.0 - x * x / 6.0;
    return std::sin(x) / x;
}
inline double cosc(double x)
{
    if (std::fabs(x) < 1e-4)
        return x / 2.0 - x * x * x / 24.0;
    return (1.0 - std::cos(x)) / x;
}

} // namespace ctl_detail

#endif
