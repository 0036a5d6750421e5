// The one parser of numbers in a query string (?key=number), shared by every GET route.
#pragma once

#include <optional>
#include <string>

namespace httplib {
struct Request;
}

namespace jamflow::http {

// Whether the range's lower end is allowed: (lo, hi] or [lo, hi].
enum class LowerEnd { open, closed };

// ?key=x as a decimal number (std::from_chars' general format: no hex such as 0x1p-3 or 0x10, no
// inf or nan, no blanks), given at most once, in (lo, hi] (LowerEnd::open) or [lo, hi].
// nullopt when the key is absent. Anything else throws RequestError(400, key, ...) naming the
// key and the allowed range.
std::optional<double> query_number(const httplib::Request& req, const std::string& key, double lo, double hi,
                                   LowerEnd lower = LowerEnd::open);

}  // namespace jamflow::http
