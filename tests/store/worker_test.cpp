// jamflow-worker work against a real SQLite file: many processes, kill -9, SIGTERM, unstable runs.
#include <gtest/gtest.h>
TEST(Worker, Placeholder) {}
