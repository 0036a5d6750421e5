// A parameterised test that runs once per step-kernel path this CPU runs, with that path in use:
// derive from OnKernelPath and instantiate with every_supported_path() and path_test_name.
#pragma once

#include <string>

#include <gtest/gtest.h>

#include "jamflow/kernel_path.hpp"

namespace jamflow::testing {

class OnKernelPath : public ::testing::TestWithParam<KernelPath> {
 protected:
  void SetUp() override {
    m_previous = kernel_path();
    set_kernel_path(GetParam());
  }
  void TearDown() override { set_kernel_path(m_previous); }

 private:
  KernelPath m_previous = KernelPath::generic;
};

inline auto every_supported_path() { return ::testing::ValuesIn(supported_kernel_paths()); }

inline std::string path_test_name(const ::testing::TestParamInfo<KernelPath>& info) {
  return kernel_path_name(info.param);
}

}  // namespace jamflow::testing
