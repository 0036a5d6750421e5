// The table of lent cores (worker/core_share.hpp): borrowing an idle sibling's core, handing it
// back when the owner claims a job, across a fork as the supervisor's processes share it, and
// forgetting what a dead process held.
#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <thread>

#include "core_share.hpp"

namespace jamflow::worker {
namespace {

using std::chrono::milliseconds;

TEST(CoreShare, ARunningProcessBorrowsIdleCoresAndTheOwnerGetsItsCoreBack) {
  CoreShare share(3);
  EXPECT_TRUE(share.take_own(0, milliseconds(0)));
  EXPECT_EQ(share.holder(0), 0);
  EXPECT_EQ(share.rebalance(0), 3);  // slots 1 and 2 have no job
  EXPECT_EQ(share.holder(1), 0);
  EXPECT_EQ(share.holder(2), 0);

  // Slot 1, in another process (as after the supervisor's fork), claims a job: it waits for its
  // core while slot 0 keeps rebalancing, as a running job does.
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    const bool taken = share.take_own(1, milliseconds(5000));
    ::_exit(taken && share.holder(1) == 1 ? 0 : 1);
  }
  int status = 0;
  pid_t ended = 0;
  for (int k = 0; k < 1000 && ended == 0; ++k) {
    share.rebalance(0);
    std::this_thread::sleep_for(milliseconds(5));
    ended = ::waitpid(child, &status, WNOHANG);
  }
  ASSERT_EQ(ended, child);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0) << "the owner did not get its core back";
  EXPECT_EQ(share.holder(1), 1);     // the child died holding it
  EXPECT_EQ(share.rebalance(0), 2);  // slot 0 keeps its own and slot 2's, not slot 1's
  share.forget(1);                   // the supervisor reaped it
  EXPECT_EQ(share.rebalance(0), 3);

  share.return_borrowed(0);  // the run is over; the delivery may wait on the queue
  EXPECT_EQ(share.holder(0), 0);
  EXPECT_EQ(share.holder(1), -1);
  EXPECT_EQ(share.holder(2), -1);
  share.release_all(0);
  EXPECT_EQ(share.holder(0), -1);
}

TEST(CoreShare, AnOwnerOutOfPatienceRunsOnOneThreadAndTakesItsCoreWhenItComes) {
  CoreShare share(2);
  share.take_own(0, milliseconds(0));
  ASSERT_EQ(share.rebalance(0), 2);
  // Nobody rebalances (slot 0 is stuck between steps): slot 1 gives up waiting.
  EXPECT_FALSE(share.take_own(1, milliseconds(30)));
  EXPECT_EQ(share.rebalance(1), 1);  // one thread anyway, and it asks for its core
  EXPECT_EQ(share.rebalance(0), 1);  // slot 0 hands it back
  EXPECT_EQ(share.rebalance(1), 1);
  EXPECT_EQ(share.holder(1), 1);
  EXPECT_EQ(share.rebalance(0), 1);  // and does not borrow it again while slot 1 runs
  EXPECT_THROW(CoreShare(0), std::invalid_argument);
  EXPECT_THROW(CoreShare(CoreShare::k_max_slots + 1), std::invalid_argument);
}

TEST(CoreShare, TheLeaseHoldsTheOwnCoreForOneJob) {
  CoreShare share(2);
  {
    const CoreLease lease(&share, 1, milliseconds(0));
    EXPECT_EQ(share.holder(1), 1);
    EXPECT_EQ(share.rebalance(1), 2);
  }
  EXPECT_EQ(share.holder(0), -1);
  EXPECT_EQ(share.holder(1), -1);
  const CoreLease without(nullptr, 0, milliseconds(0));  // --no-core-lending: nothing to hold
}

}  // namespace
}  // namespace jamflow::worker
