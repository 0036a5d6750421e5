// The sweep list and the fc_search driver against the store's size: for each size, a fresh
// store holding that many fc_search sweeps of --series series each (their f = 0 jobs queued, no
// worker: what an idle server holds), a real ApiServer on loopback, then the median of
// --repeats GET /v1/sweeps (sweeps listed per second), the store reads one list costs, the
// route's two store queries alone, the driver's first pass (every search evaluated once) and an
// idle pass after it (its reads and time). Prints one row per size.
//
//   sweep_list [--sizes 100,1000,10000] [--series 10] [--repeats 5]
#include <httplib.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "jamflow/http/server.hpp"
#include "jamflow/store/job_store.hpp"
#include "jamflow/sweep/sweep_request.hpp"

namespace {

using Clock = std::chrono::steady_clock;
using nlohmann::json;

double seconds_since(Clock::time_point start) { return std::chrono::duration<double>(Clock::now() - start).count(); }

double median(std::vector<double> values) {
  std::sort(values.begin(), values.end());
  return values[values.size() / 2];
}

struct Row {
  int searches = 0;
  std::int64_t jobs = 0;
  double fill_s = 0.0, list_s = 0.0, pass_s = 0.0;
  double store_list_s = 0.0, store_steps_s = 0.0;  // the route's two queries alone
  double first_pass_s = 0.0;                       // the driver's first pass: every search evaluated
  std::int64_t list_reads = 0, pass_reads = 0;
  std::size_t listed = 0;
};

Row measure(int searches, int series, int repeats) {
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("jamflow_sweep_list_" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  jamflow::http::ServerOptions options;
  options.db_path = (dir / "jobs.sqlite").string();
  options.data_dir = (dir / "data").string();
  options.search_poll = std::chrono::milliseconds(0);  // passes by hand
  Row row;
  row.searches = searches;
  {
    jamflow::http::ApiServer server(options);
    jamflow::store::JobStore& store = server.job_store();
    const auto fill = Clock::now();
    const json defaults = {{"L", 20}};
    for (int k = 0; k < searches; ++k) {
      json phi0 = json::array();
      jamflow::store::SweepSubmission submission;
      for (int i = 0; i < series; ++i) {
        const double value = 0.85 + 1e-6 * (series * k + i);
        phi0.push_back(value);
        submission.scenes.push_back(jamflow::sweep::make_scene(defaults, value, 10.0, 0.0, 1));
      }
      submission.name = "search " + std::to_string(k);
      submission.request_json = json{
          {"name", submission.name},
          {"phi0", phi0},
          {"H", {10}},
          {"fc_search", json::object()},
          {"defaults", defaults}}.dump();
      row.jobs += store.submit_sweep(submission).jobs;
    }
    row.fill_s = seconds_since(fill);
    const int port = server.bind_to_any_port();
    std::thread listener([&] { server.listen_after_bind(); });
    while (!server.is_running()) std::this_thread::sleep_for(std::chrono::milliseconds(1));
    httplib::Client client("127.0.0.1", port);
    client.set_read_timeout(600, 0);
    std::vector<double> times;
    for (int r = 0; r < repeats; ++r) {
      const std::int64_t reads = store.read_count();
      const auto start = Clock::now();
      const auto res = client.Get("/v1/sweeps");
      times.push_back(seconds_since(start));
      row.list_reads = store.read_count() - reads;
      if (!res || res->status != 200) {
        std::fprintf(stderr, "sweep_list: GET /v1/sweeps failed\n");
        std::exit(1);
      }
      row.listed = json::parse(res->body).at("sweeps").size();
    }
    row.list_s = median(times);
    std::vector<double> list_times, steps_times;
    for (int r = 0; r < repeats; ++r) {
      auto start = Clock::now();
      store.list_sweeps();
      list_times.push_back(seconds_since(start));
      start = Clock::now();
      store.computed_particle_steps_of_every_sweep();
      steps_times.push_back(seconds_since(start));
    }
    row.store_list_s = median(list_times);
    row.store_steps_s = median(steps_times);
    const auto first = Clock::now();
    server.search_pass();  // the first pass evaluates every search once
    row.first_pass_s = seconds_since(first);
    times.clear();
    for (int r = 0; r < repeats; ++r) {
      const std::int64_t reads = store.read_count();
      const auto start = Clock::now();
      server.search_pass();
      times.push_back(seconds_since(start));
      row.pass_reads = store.read_count() - reads;
    }
    row.pass_s = median(times);
    server.stop();
    listener.join();
  }
  std::filesystem::remove_all(dir);
  return row;
}

}  // namespace

namespace {

// The bench itself; main() turns an escaped error into a message and exit status 1.
int run(int argc, char** argv) {
  std::vector<int> sizes{100, 1000, 10000};
  int series = 10, repeats = 5;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string flag = argv[i], value = argv[i + 1];
    if (flag == "--sizes") {
      sizes.clear();
      std::stringstream list(value);
      for (std::string item; std::getline(list, item, ',');) sizes.push_back(std::stoi(item));
    } else if (flag == "--series") {
      series = std::stoi(value);
    } else if (flag == "--repeats") {
      repeats = std::max(1, std::stoi(value));
    } else {
      std::fprintf(stderr, "usage: sweep_list [--sizes 100,1000,10000] [--series 10] [--repeats 5]\n");
      return 2;
    }
  }
  std::printf("| searches | jobs | fill s | GET /v1/sweeps median ms | sweeps listed/s | store reads per list | "
              "list_sweeps ms | computed steps ms | first pass s | idle pass ms | store reads per idle pass |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|---|---|\n");
  for (const int size : sizes) {
    const Row row = measure(size, series, repeats);
    std::printf("| %d | %lld | %.1f | %.1f | %.0f | %lld | %.1f | %.1f | %.2f | %.3f | %lld |\n", row.searches,
                static_cast<long long>(row.jobs), row.fill_s, 1e3 * row.list_s,
                static_cast<double>(row.listed) / row.list_s, static_cast<long long>(row.list_reads),
                1e3 * row.store_list_s, 1e3 * row.store_steps_s, row.first_pass_s, 1e3 * row.pass_s,
                static_cast<long long>(row.pass_reads));
    std::fflush(stdout);
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return run(argc, argv);
  } catch (const std::exception& error) {
    std::fprintf(stderr, "sweep_list: %s\n", error.what());
  } catch (...) {
    std::fprintf(stderr, "sweep_list: an unknown error\n");
  }
  return 1;
}
