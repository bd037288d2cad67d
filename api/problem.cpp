#include "api/problem.h"

namespace terrain::api {

ApiError::ApiError(int status_, std::string type_, std::string title_, std::string detail, std::string parameter_)
    : std::runtime_error(std::move(detail)),
      status(status_),
      type(std::move(type_)),
      title(std::move(title_)),
      parameter(std::move(parameter_)) {}

ApiError bad_parameter(const std::string& parameter, const std::string& detail) {
    return ApiError(400, "invalid-parameter", "Invalid request parameter", detail, parameter);
}

ApiError not_found(const std::string& detail) { return ApiError(404, "not-found", "Not found", detail); }

nlohmann::json problem_json(int status, const std::string& type, const std::string& title,
                            const std::string& detail, const std::string& parameter) {
    nlohmann::json j = {{"type", "urn:terrain-lod:problem:" + type},
                        {"title", title},
                        {"status", status},
                        {"detail", detail}};
    if (!parameter.empty()) j["parameter"] = parameter;
    return j;
}

nlohmann::json problem_json(const ApiError& e) { return problem_json(e.status, e.type, e.title, e.what(), e.parameter); }

const char* status_title(int status) {
    switch (status) {
        case 400: return "Bad request";
        case 401: return "Unauthorized";
        case 403: return "Forbidden";
        case 404: return "Not found";
        case 405: return "Method not allowed";
        case 406: return "Not acceptable";
        case 409: return "Conflict";
        case 411: return "Length required";
        case 413: return "Payload too large";
        case 414: return "URI too long";
        case 415: return "Unsupported media type";
        case 416: return "Range not satisfiable";
        case 422: return "Unprocessable content";
        case 429: return "Too many requests";
        case 500: return "Internal server error";
        case 501: return "Not implemented";
        case 503: return "Service unavailable";
        default: return status >= 500 ? "Server error" : "Client error";
    }
}

}  // namespace terrain::api
