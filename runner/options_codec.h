// The proto <-> core Options conversion, written once for every Options
// struct with a parameter table (core/util/params.h): each parameter is found
// in the configuration message by its name through protobuf reflection, and
// enums go by the names of their values (core CatchRule::kSimultaneous <->
// proto SIMULTANEOUS), never by their numbers.
//
// FromProto takes a field's value where it is set and `base`'s where it is
// not (base: the core defaults, or a preset); ToProto sets every parameter's
// field, so ToProto(FromProto(m)) is the resolved form of m.
// CheckParamTable says whether a table and a message type agree; the registry
// checks every registered pair once, loudly, before its first use.
#pragma once

#include <string>
#include <type_traits>
#include <vector>

#include "absl/strings/str_cat.h"
#include "core/util/check.h"
#include "core/util/params.h"
#include "google/protobuf/descriptor.h"
#include "google/protobuf/message.h"

namespace mmrl::runner {

namespace internal {

using google::protobuf::FieldDescriptor;

inline const FieldDescriptor* FieldOf(const google::protobuf::Descriptor* d, const char* name) {
  const FieldDescriptor* f = d->FindFieldByName(name);
  MMRL_CHECK(f != nullptr, absl::StrCat(d->full_name(), " has no field '", name,
                                        "' (runner::CheckParamTable tells what differs)"));
  return f;
}

template <class T>
constexpr FieldDescriptor::CppType CppTypeOf() {
  if constexpr (std::is_same_v<T, double>) return FieldDescriptor::CPPTYPE_DOUBLE;
  if constexpr (std::is_same_v<T, int>) return FieldDescriptor::CPPTYPE_INT32;
  if constexpr (std::is_same_v<T, bool>) return FieldDescriptor::CPPTYPE_BOOL;
  if constexpr (std::is_enum_v<T>) return FieldDescriptor::CPPTYPE_ENUM;
}

template <class E>
E CoreEnum(const FieldDescriptor* f, const google::protobuf::EnumValueDescriptor* v) {
  for (const EnumName<E>& e : EnumNames(E{})) {
    if (e.name == v->name()) return e.value;
  }
  MMRL_CHECK(false, absl::StrCat(f->full_name(), " = ", v->name(), " has no core enumerator"));
  return E{};
}

template <class E>
const google::protobuf::EnumValueDescriptor* ProtoEnum(const FieldDescriptor* f, E value) {
  for (const EnumName<E>& e : EnumNames(E{})) {
    if (e.value == value) {
      const auto* v = f->enum_type()->FindValueByName(e.name);
      MMRL_CHECK(v != nullptr, absl::StrCat(f->full_name(), " has no value ", e.name));
      return v;
    }
  }
  MMRL_CHECK(false, absl::StrCat(f->full_name(), ": core enumerator ", static_cast<int>(value),
                                 " has no name"));
  return nullptr;
}

}  // namespace internal

template <HasParams Options>
Options FromProto(const google::protobuf::Message& m, Options base = Options{}) {
  const auto* d = m.GetDescriptor();
  const auto* r = m.GetReflection();
  ForEachParam<Options>([&](const auto& p) {
    using T = typename std::remove_cvref_t<decltype(p)>::Value;
    const auto* f = internal::FieldOf(d, p.name);
    if (!r->HasField(m, f)) return;
    T& out = base.*p.member;
    if constexpr (std::is_same_v<T, double>) out = r->GetDouble(m, f);
    if constexpr (std::is_same_v<T, int>) out = r->GetInt32(m, f);
    if constexpr (std::is_same_v<T, bool>) out = r->GetBool(m, f);
    if constexpr (std::is_enum_v<T>) out = internal::CoreEnum<T>(f, r->GetEnum(m, f));
  });
  return base;
}

template <HasParams Options>
void ToProto(const Options& o, google::protobuf::Message* m) {
  const auto* d = m->GetDescriptor();
  const auto* r = m->GetReflection();
  ForEachParam<Options>([&](const auto& p) {
    using T = typename std::remove_cvref_t<decltype(p)>::Value;
    const auto* f = internal::FieldOf(d, p.name);
    const T& v = o.*p.member;
    if constexpr (std::is_same_v<T, double>) r->SetDouble(m, f, v);
    if constexpr (std::is_same_v<T, int>) r->SetInt32(m, f, v);
    if constexpr (std::is_same_v<T, bool>) r->SetBool(m, f, v);
    if constexpr (std::is_enum_v<T>) r->SetEnum(m, f, internal::ProtoEnum(f, v));
  });
}

// "" if Options' table and message type `d` agree: every parameter names an
// optional (presence-tracking) singular field of its type, an enum's core and
// proto value names are the same set, and every field of `d` is a parameter
// or one of `handled_elsewhere` (e.g. mlqc's preset). Otherwise what differs.
template <HasParams Options>
std::string CheckParamTable(const google::protobuf::Descriptor* d,
                            const std::vector<std::string>& handled_elsewhere = {}) {
  using google::protobuf::FieldDescriptor;
  std::string err;
  ForEachParam<Options>([&](const auto& p) {
    using T = typename std::remove_cvref_t<decltype(p)>::Value;
    const FieldDescriptor* f = d->FindFieldByName(p.name);
    if (f == nullptr) {
      absl::StrAppend(&err, "parameter '", p.name, "' has no field in ", d->full_name(), "; ");
      return;
    }
    if (f->cpp_type() != internal::CppTypeOf<T>() || f->is_repeated() || !f->has_presence()) {
      absl::StrAppend(&err, f->full_name(), " is a ", f->cpp_type_name(),
                      ", not an optional field of the parameter's type; ");
      return;
    }
    if constexpr (std::is_enum_v<T>) {
      const auto names = EnumNames(T{});
      if (static_cast<int>(names.size()) != f->enum_type()->value_count()) {
        absl::StrAppend(&err, f->full_name(), ": ", names.size(), " core enumerators vs ",
                        f->enum_type()->value_count(), " proto values; ");
      }
      for (const EnumName<T>& e : names) {
        if (f->enum_type()->FindValueByName(e.name) == nullptr) {
          absl::StrAppend(&err, f->full_name(), " has no value ", e.name, "; ");
        }
      }
    }
  });
  for (int i = 0; i < d->field_count(); ++i) {
    const std::string& name = d->field(i)->name();
    bool elsewhere = false;
    for (const std::string& h : handled_elsewhere) elsewhere |= h == name;
    bool in_table = false;
    ForEachParam<Options>([&](const auto& p) { in_table |= p.name == name; });
    if (!in_table && !elsewhere) {
      absl::StrAppend(&err, "field ", d->field(i)->full_name(), " is not in the parameter table; ");
    }
  }
  return err;
}

}  // namespace mmrl::runner
