// Early-return helpers for absl::Status / absl::StatusOr. Debian bookworm's
// Abseil (20220623) ships no ABSL_RETURN_IF_ERROR / ABSL_ASSIGN_OR_RETURN, so
// we define our own, once, here.
//
//   MMRL_RETURN_IF_ERROR(db.Exec("BEGIN"));           // expr is an absl::Status
//   MMRL_ASSIGN_OR_RETURN(int64_t id, store.Insert());  // expr is a StatusOr<T>
//   MMRL_ASSIGN_OR_RETURN(existing_var, store.Insert());
//
// MMRL_ASSIGN_OR_RETURN expands to several statements: do not use it as the
// body of an unbraced `if`. The left-hand side must not contain a top-level
// comma (write `auto [a, b]` through a named temporary instead).
#pragma once

#include <utility>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

#define MMRL_STATUS_CONCAT_INNER_(a, b) a##b
#define MMRL_STATUS_CONCAT_(a, b) MMRL_STATUS_CONCAT_INNER_(a, b)

#define MMRL_RETURN_IF_ERROR(expr) \
  MMRL_RETURN_IF_ERROR_IMPL_(MMRL_STATUS_CONCAT_(mmrl_status_, __LINE__), expr)
#define MMRL_RETURN_IF_ERROR_IMPL_(tmp, expr) \
  do {                                        \
    ::absl::Status tmp = (expr);              \
    if (!tmp.ok()) return tmp;                \
  } while (false)

#define MMRL_ASSIGN_OR_RETURN(lhs, expr) \
  MMRL_ASSIGN_OR_RETURN_IMPL_(MMRL_STATUS_CONCAT_(mmrl_statusor_, __LINE__), lhs, expr)
#define MMRL_ASSIGN_OR_RETURN_IMPL_(tmp, lhs, expr) \
  auto tmp = (expr);                                \
  if (!tmp.ok()) return std::move(tmp).status();    \
  lhs = std::move(tmp).value()
