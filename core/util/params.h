// Parameter tables: every Options struct lists its parameters once, by name,
// next to their declarations, so that code outside core (runner/: the proto
// <-> Options conversion) handles every parameter of every environment and
// agent with one loop instead of one line per field and direction.
//
//   struct FlatQOptions {
//     double gamma = 0.9;  // discount factor [P]     <- default, units, symbol
//     ...
//     static constexpr auto Params() {
//       return std::tuple{Param("gamma", &FlatQOptions::gamma), ...};
//     }
//   };
//
// A parameter's name is its configuration name: the field of the same name in
// proto/mmrl/v1/config.proto (runner/options_codec.h checks that the two
// agree, field by field and type by type). Supported types: double, int, bool
// and enums with an EnumNames() overload (below). Adding a parameter is one
// member with its default plus one Param entry (and the .proto field).
#pragma once

#include <span>
#include <tuple>
#include <type_traits>

namespace mmrl {

// One parameter: its configuration name and the member that holds it.
template <class Options, class T>
struct Param {
  static_assert(std::is_same_v<T, double> || std::is_same_v<T, int> || std::is_same_v<T, bool> ||
                    std::is_enum_v<T>,
                "a parameter is a double, an int, a bool or an enum");
  using Value = T;
  const char* name;
  T Options::*member;

  constexpr Param(const char* n, T Options::*m) : name(n), member(m) {}
};

// The configuration name of an enumerator. Every enum used in a table has an
// overload, found by argument-dependent lookup,
//   constexpr std::span<const EnumName<E>> EnumNames(E);
// listing each enumerator once with the name of the proto enum value it
// stands for (e.g. {CatchRule::kSimultaneous, "SIMULTANEOUS"}); the
// conversion goes by these names, never by the numeric values.
template <class E>
struct EnumName {
  E value;
  const char* name;
};

// An Options struct with a parameter table.
template <class Options>
concept HasParams = requires {
  std::tuple_size<decltype(Options::Params())>::value;
};

// Calls f(param) for every parameter of Options, in table order.
template <HasParams Options, class F>
constexpr void ForEachParam(F&& f) {
  std::apply([&](const auto&... p) { (f(p), ...); }, Options::Params());
}

}  // namespace mmrl
