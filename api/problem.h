// Errors of the REST API as RFC 9457 "problem details" (application/problem+json):
// {"type", "title", "status", "detail"} plus optional members (e.g. "parameter").
// Every handler reports a client or server problem by throwing ApiError; the routes turn it into
// the response, so no handler writes an error body by hand.
#pragma once

#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>

namespace terrain::api {

constexpr const char* kProblemContentType = "application/problem+json";

struct ApiError : std::runtime_error {
    int status;
    std::string type;   // short slug; the problem "type" is "urn:terrain-lod:problem:<slug>"
    std::string title;  // fixed per slug, human readable
    std::string parameter;  // the query parameter / field at fault, "" when none
    ApiError(int status, std::string type, std::string title, std::string detail, std::string parameter = "");
};

// Shorthands for the common cases; `detail` names the parameter and what is wrong with it.
ApiError bad_parameter(const std::string& parameter, const std::string& detail);  // 400 invalid-parameter
ApiError not_found(const std::string& detail);                                     // 404 not-found

nlohmann::json problem_json(int status, const std::string& type, const std::string& title,
                            const std::string& detail, const std::string& parameter = "");
nlohmann::json problem_json(const ApiError& e);
// The standard title of an HTTP status (for problems the routes did not raise: 404 no route, 413...).
const char* status_title(int status);

}  // namespace terrain::api
