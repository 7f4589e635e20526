// Partitioned builds from the command line: partitions run as concurrent
// processes, --status, merge and their errors; and the same build run on a
// real scheduler, a one-node Slurm cluster (munged, slurmctld, slurmd) that
// the test starts in a temporary directory, as the job array of
// samples/cluster/planet-build.sbatch and a merge job that depends on it.
#include <arpa/inet.h>
#include <fcntl.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "cli_test_util.h"
#include "temp_dir.h"

namespace planet {
namespace {

namespace fs = std::filesystem;
using testing::CommandResult;
using testing::RunPlanetTile;
using testing::RunProgram;

const std::string kEgm = PLANET_DATA_DIR "/egm96_15.tif";
const std::string kSamples = PLANET_SOURCE_DIR "/samples/cluster";

std::map<std::string, std::string> Contents(const fs::path& root) {
  return testing::TreeContents(root);
}

std::vector<std::string> BuildArgs(const std::string& output, std::vector<std::string> extra = {}) {
  std::vector<std::string> args = {"build", kEgm, "-o", output, "--tile-size", "64",
                                   "--max-level", "2", "-j", "1"};
  args.insert(args.end(), extra.begin(), extra.end());
  return args;
}

using CliPartition = testing::TempDirTest;

TEST_F(CliPartition, ConcurrentPartitionsMergeToTheSingleBuild) {
  for (const std::string format : {"directory", "archive"}) {
    const std::string single = Path("single-" + format), out = Path("out-" + format);
    ASSERT_EQ(RunPlanetTile(BuildArgs(single, {"--format", format})).status, 0);
    // Nothing yet: --status says so and exits 3.
    CommandResult st = RunPlanetTile(BuildArgs(out, {"--status"}));
    EXPECT_EQ(st.status, 3) << st.out << st.err;
    // Partition 2 of 3 alone: 1 of 3 done.
    CommandResult two = RunPlanetTile(BuildArgs(out, {"--format", format, "--partition", "2/3"}));
    ASSERT_EQ(two.status, 0) << two.err;
    EXPECT_NE(two.out.find("partition 2/3 of " + out + ": units"), std::string::npos) << two.out;
    st = RunPlanetTile(BuildArgs(out, {"--status"}));
    EXPECT_EQ(st.status, 3);
    EXPECT_NE(st.out.find("1 of 3 partitions done"), std::string::npos) << st.out;
    EXPECT_NE(st.out.find("not done:  1, 3"), std::string::npos) << st.out;
    // The merge refuses, naming the partitions to run.
    CommandResult early = RunPlanetTile({"merge", "-o", out});
    EXPECT_EQ(early.status, 2);
    EXPECT_NE(early.err.find("2 of 3 partitions"), std::string::npos) << early.err;
    EXPECT_NE(early.err.find("(1, 3)"), std::string::npos) << early.err;
    // All three at once (2 again: already done), as a scheduler would run them.
    std::vector<CommandResult> runs(3);
    std::vector<std::thread> threads;
    for (int i = 1; i <= 3; ++i) {
      threads.emplace_back([&, i] {
        runs[i - 1] = RunPlanetTile(
            BuildArgs(out, {"--format", format, "--partition", std::to_string(i) + "/3"}));
      });
    }
    for (auto& t : threads) t.join();
    for (const CommandResult& r : runs) ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_NE(runs[1].out.find("partition 2/3 of " + out + " is already done"), std::string::npos)
        << runs[1].out;
    st = RunPlanetTile(BuildArgs(out, {"--status"}));
    EXPECT_EQ(st.status, 0) << st.out;
    EXPECT_NE(st.out.find("3 of 3 partitions done"), std::string::npos) << st.out;
    CommandResult merged = RunPlanetTile({"merge", "-o", out, "-j", "2"});
    ASSERT_EQ(merged.status, 0) << merged.err;
    EXPECT_NE(merged.out.find("merged pyramid " + out), std::string::npos) << merged.out;
    EXPECT_TRUE(Contents(single) == Contents(out)) << format;
    EXPECT_EQ(RunPlanetTile({"verify", out}).status, 0);
    st = RunPlanetTile(BuildArgs(out, {"--status"}));
    EXPECT_EQ(st.status, 0);
    EXPECT_NE(st.out.find("a finished pyramid"), std::string::npos) << st.out;
  }
}

TEST_F(CliPartition, UsageErrorsExitTwo) {
  for (const char* bad : {"0/2", "3/2", "x", "1/0", "2"}) {
    const CommandResult r = RunPlanetTile(BuildArgs(Path("o"), {"--partition", bad}));
    EXPECT_EQ(r.status, 2) << bad;
    EXPECT_NE(r.err.find("--partition"), std::string::npos) << r.err;
  }
  EXPECT_FALSE(fs::exists(Path("o.partial")));
  EXPECT_EQ(RunPlanetTile({"merge", "-o", Path("nothing")}).status, 2);
  EXPECT_EQ(RunPlanetTile({"merge", "-o", Path("nothing"), "--partitions", "0"}).status, 2);
  EXPECT_EQ(RunPlanetTile({"merge"}).status, 2);
}

// ---------------------------------------------------------------------------
// Slurm.

std::string FindProgram(const std::string& name) {
  for (const char* dir : {"/usr/bin", "/usr/sbin", "/usr/local/bin", "/usr/local/sbin"}) {
    const fs::path p = fs::path(dir) / name;
    if (access(p.c_str(), X_OK) == 0) return p.string();
  }
  return "";
}

// A TCP port nothing listens on now (the kernel's choice).
int FreePort() {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  socklen_t len = sizeof a;
  int port = 0;
  if (bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0 &&
      getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len) == 0) {
    port = ntohs(a.sin_port);
  }
  close(fd);
  return port;
}

std::string Tail(const fs::path& p, std::size_t n = 1500) {
  std::ifstream in(p, std::ios::binary);
  const std::string s((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  return s.size() > n ? s.substr(s.size() - n) : s;
}

// A one-node Slurm cluster of its own: munged, slurmctld and slurmd in the
// foreground, configured in a fresh directory of its own (short: munge's
// socket path must fit a sockaddr_un), on free ports; stopped by Stop (or
// the destructor), which removes the directory.
class SlurmCluster {
 public:
  SlurmCluster() {
    char name[] = "/tmp/planet-slurm-XXXXXX";
    if (mkdtemp(name)) dir_ = name;
  }
  ~SlurmCluster() {
    Stop();
    std::error_code ec;
    if (!dir_.empty()) fs::remove_all(dir_, ec);
  }
  SlurmCluster(const SlurmCluster&) = delete;
  SlurmCluster& operator=(const SlurmCluster&) = delete;

  /// The cluster's directory: configuration, state and daemon logs.
  const fs::path& dir() const { return dir_; }

  // Starts the daemons and waits for the node to be idle. On failure,
  // returns why (with the daemons' last log lines); they are stopped.
  std::string Start() {
    if (dir_.empty()) return "cannot create a directory in /tmp";
    for (const char* p : {"munged", "slurmctld", "slurmd", "sbatch", "scontrol", "sinfo"}) {
      if (FindProgram(p).empty()) {
        return std::string(p) + " is not installed (scripts/install-deps.sh: slurm-wlm munge)";
      }
    }
    char host[256] = {};
    gethostname(host, sizeof host - 1);
    node_ = std::string(host).substr(0, std::string(host).find('.'));
    for (const char* d : {"munge", "socket", "state", "spool", "log"}) fs::create_directories(dir_ / d);
    fs::permissions(dir_ / "munge", fs::perms::owner_all, fs::perm_options::replace);
    fs::permissions(dir_ / "socket", fs::perms::owner_all | fs::perms::group_exec |
                                         fs::perms::others_exec | fs::perms::group_read |
                                         fs::perms::others_read,
                    fs::perm_options::replace);
    {
      // A key of our own: munge wants 1024 random bytes readable by us alone.
      std::random_device rd;
      std::ofstream key(dir_ / "munge/munge.key", std::ios::binary);
      for (int i = 0; i < 1024; ++i) key.put(static_cast<char>(rd() & 0xFF));
    }
    fs::permissions(dir_ / "munge/munge.key", fs::perms::owner_read | fs::perms::owner_write,
                    fs::perm_options::replace);
    const std::string socket = (dir_ / "socket/munge.sock").string();
    Spawn({FindProgram("munged"), "-F", "-f", "--key-file=" + (dir_ / "munge/munge.key").string(),
           "--socket=" + socket, "--pid-file=" + (dir_ / "munge/munged.pid").string(),
           "--log-file=" + (dir_ / "log/munged.log").string(),
           "--seed-file=" + (dir_ / "munge/munged.seed").string()},
          dir_ / "log/munged.out");
    for (int i = 0; i < 100 && !fs::exists(socket); ++i) {
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    if (!fs::exists(socket)) return Fail("munged did not start", "munged.log");
    const int ctld_port = FreePort(), slurmd_port = FreePort();
    const fs::path d = dir_;
    std::ofstream conf(d / "slurm.conf");
    conf << "ClusterName=planettest\n"
         << "SlurmctldHost=" << node_ << "(127.0.0.1)\n"
         << "SlurmUser=root\nSlurmdUser=root\n"
         << "SlurmctldPort=" << ctld_port << "\nSlurmdPort=" << slurmd_port << "\n"
         << "AuthType=auth/munge\nCredType=cred/munge\nAuthInfo=socket=" << socket << "\n"
         << "StateSaveLocation=" << (d / "state").string() << "\n"
         << "SlurmdSpoolDir=" << (d / "spool").string() << "\n"
         << "SlurmctldPidFile=" << (d / "slurmctld.pid").string() << "\n"
         << "SlurmdPidFile=" << (d / "slurmd.pid").string() << "\n"
         << "SlurmctldLogFile=" << (d / "log/slurmctld.log").string() << "\n"
         << "SlurmdLogFile=" << (d / "log/slurmd.log").string() << "\n"
         << "ProctrackType=proctrack/linuxproc\nTaskPlugin=task/none\n"
         << "SelectType=select/cons_tres\nSelectTypeParameters=CR_Core\n"
         << "MpiDefault=none\nReturnToService=2\nSchedulerType=sched/backfill\n"
         << "JobCompType=jobcomp/none\nAccountingStorageType=accounting_storage/none\n"
         << "JobAcctGatherType=jobacct_gather/none\nMinJobAge=600\n"
         << "SlurmctldTimeout=30\nSlurmdTimeout=30\nMessageTimeout=20\n"
         << "NodeName=" << node_ << " NodeAddr=127.0.0.1 CPUs=2 State=UNKNOWN\n"
         << "PartitionName=test Nodes=ALL Default=YES MaxTime=INFINITE State=UP\n";
    conf.close();
    setenv("SLURM_CONF", (d / "slurm.conf").c_str(), 1);
    Spawn({FindProgram("slurmctld"), "-D", "-i"}, d / "log/slurmctld.out");
    Spawn({FindProgram("slurmd"), "-D", "-N", node_}, d / "log/slurmd.out");
    for (int i = 0; i < 150; ++i) {
      const CommandResult r = Run("sinfo", {"-h", "-o", "%T"});
      if (r.status == 0 && r.out.find("idle") != std::string::npos) return "";
      std::this_thread::sleep_for(std::chrono::milliseconds(200));
    }
    return Fail("the node did not become idle", "slurmctld.log") + "\n" + Tail(d / "log/slurmd.log");
  }

  // Runs a Slurm command against this cluster.
  CommandResult Run(const std::string& program, const std::vector<std::string>& args) const {
    return RunProgram(FindProgram(program), args);
  }

  // The state of `job` (every task of an array): "COMPLETED", "FAILED", ...
  std::vector<std::string> States(const std::string& job) const {
    std::vector<std::string> states;
    const CommandResult r = Run("scontrol", {"show", "job", "-o", job});
    std::size_t at = 0;
    while ((at = r.out.find("JobState=", at)) != std::string::npos) {
      at += 9;
      states.push_back(r.out.substr(at, r.out.find(' ', at) - at));
    }
    return states;
  }

  void Stop() {
    if (!pids_.empty()) Run("scancel", {"--full", "--quiet", "--user=root"});
    // Daemons last started first stopped: slurmd, slurmctld, munged.
    for (auto it = pids_.rbegin(); it != pids_.rend(); ++it) {
      kill(*it, SIGTERM);
      int status = 0;
      bool gone = false;
      for (int i = 0; i < 100 && !gone; ++i) {
        gone = waitpid(*it, &status, WNOHANG) == *it;
        if (!gone) std::this_thread::sleep_for(std::chrono::milliseconds(50));
      }
      if (!gone) {
        kill(*it, SIGKILL);
        waitpid(*it, &status, 0);
      }
    }
    pids_.clear();
    unsetenv("SLURM_CONF");
  }

 private:
  void Spawn(const std::vector<std::string>& argv, const fs::path& log) {
    const pid_t pid = fork();
    if (pid == 0) {
      const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0600);
      dup2(fd, 1);
      dup2(fd, 2);
      std::vector<char*> args;
      for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
      args.push_back(nullptr);
      execv(args[0], args.data());
      _exit(127);
    }
    pids_.push_back(pid);
  }
  std::string Fail(const std::string& what, const std::string& log) {
    const std::string why = what + ":\n" + Tail(dir_ / "log" / log);
    Stop();
    return why;
  }

  fs::path dir_;
  std::string node_;
  std::vector<pid_t> pids_;
};

using CliSlurm = testing::TempDirTest;

TEST_F(CliSlurm, JobArrayOfPartitionsAndAMergeJobBuildTheSinglePyramid) {
  SlurmCluster cluster;
  const std::string why = cluster.Start();
  if (!why.empty()) GTEST_SKIP() << "Slurm could not be started here: " << why;

  const std::string single = Path("single"), out = Path("out");
  ASSERT_EQ(RunPlanetTile(BuildArgs(single)).status, 0);
  const std::string env = std::string("--export=ALL,PLANET_TILE=") + PLANET_TILE_PATH;
  const CommandResult array = cluster.Run(
      "sbatch", {"--parsable", "--array=1-3", "--output=" + Path("part-%a.log"), env,
                 kSamples + "/planet-build.sbatch", kEgm, out, "--tile-size", "64", "--max-level",
                 "2"});
  ASSERT_EQ(array.status, 0) << array.err;
  const std::string array_job = array.out.substr(0, array.out.find_first_of(";\n"));
  const CommandResult merge = cluster.Run(
      "sbatch", {"--parsable", "--dependency=afterok:" + array_job, "--kill-on-invalid-dep=yes",
                 "--output=" + Path("merge.log"), env, kSamples + "/planet-merge.sbatch", out});
  ASSERT_EQ(merge.status, 0) << merge.err;
  const std::string merge_job = merge.out.substr(0, merge.out.find_first_of(";\n"));

  // Wait for the merge to end (at most three minutes).
  std::string state;
  const auto until = std::chrono::steady_clock::now() + std::chrono::minutes(3);
  while (std::chrono::steady_clock::now() < until) {
    const auto states = cluster.States(merge_job);
    state = states.empty() ? "" : states.front();
    if (state != "" && state != "PENDING" && state != "RUNNING" && state != "CONFIGURING" &&
        state != "COMPLETING") {
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
  }
  const auto parts = cluster.States(array_job);
  ASSERT_EQ(parts.size(), 3u);
  for (const std::string& s : parts) EXPECT_EQ(s, "COMPLETED");
  ASSERT_EQ(state, "COMPLETED") << Tail(Path("merge.log")) << Tail(Path("part-1.log"))
                                << Tail(cluster.dir() / "log/slurmctld.log");
  EXPECT_NE(Tail(Path("part-2.log")).find("partition 2/3 of " + out), std::string::npos)
      << Tail(Path("part-2.log"));
  EXPECT_NE(Tail(Path("merge.log")).find("merged pyramid " + out), std::string::npos);
  EXPECT_TRUE(Contents(single) == Contents(out));
  cluster.Stop();
}

}  // namespace
}  // namespace planet
