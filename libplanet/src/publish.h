// Atomic publication of a finished pyramid (docs/formats.md, "Publication"):
// how `build`, `add` and `merge` replace the pyramid at a path so that every
// reader, in any process, sees entirely the old pyramid or entirely the new
// one, never a mix, and the path is never missing.
//
// A pyramid is staged beside its final path and published with one
// renameat2(RENAME_EXCHANGE): the new tree (or archive file) takes the path
// and the old one moves, whole, to a retired name beside it
// ("PYRAMID.retired-<ms>-<pid>-<n>"). Readers of a directory pyramid hold
// an open descriptor of the tree they opened (with a shared flock on it) and
// resolve every file beneath that descriptor, so they keep reading the old
// generation until they reopen the path. A retired directory is removed once
// no reader holds its lock and kRetiredGraceSeconds have passed; a retired
// archive file is unlinked at once (its readers keep the open file).
#pragma once

#include <chrono>
#include <filesystem>

namespace planet::detail {

/// How long a retired generation directory is kept after it was replaced,
/// even with no reader holding it: covers a reader that opened the path a
/// moment before the switch and has not yet taken its lock.
inline constexpr int kRetiredGraceSeconds = 10;

/// Makes `staged` (a finished pyramid: a directory or an archive file, on
/// the same file system) the pyramid at `final_path`, as the header
/// describes; when `final_path` did not exist, a plain rename. Where the
/// file system cannot exchange (RENAME_EXCHANGE unsupported), the old
/// pyramid is renamed away first: then readers opening the path in between
/// find nothing for an instant (docs/formats.md says so). Sweeps retired
/// generations afterwards. Throws std::runtime_error naming both paths.
void PublishPyramid(const std::filesystem::path& staged, const std::filesystem::path& final_path);

/// Removes the retired generations of `final_path` that no reader holds and
/// that were retired at least `grace` ago. Never throws; returns how many it
/// removed.
int SweepRetiredGenerations(const std::filesystem::path& final_path,
                            std::chrono::seconds grace = std::chrono::seconds(
                                kRetiredGraceSeconds)) noexcept;

/// Takes a shared lock on an open generation directory for as long as the
/// descriptor stays open (flock LOCK_SH: the sweeper's LOCK_EX fails while
/// any reader holds it). Returns false when the directory was removed
/// meanwhile (then reopen the path).
bool LockGenerationShared(int directory_fd);

}  // namespace planet::detail
