#include "planet/tile_stream.h"

#include <chrono>
#include <cmath>
#include <condition_variable>
#include <mutex>
#include <set>
#include <stdexcept>
#include <thread>
#include <unordered_map>
#include <utility>

#include "byte_lru.h"
#include "pyramid_sample.h"

namespace planet {

namespace {

// The generation answered now, with what is derived from its manifest.
struct GenerationState {
  std::shared_ptr<const PyramidGeneration> generation;
  Body body;
  Mapping mapping;
};

std::shared_ptr<const GenerationState> MakeState(std::shared_ptr<const PyramidGeneration> g) {
  const PyramidManifest& m = g->manifest();
  return std::make_shared<const GenerationState>(
      GenerationState{std::move(g), m.GetBody(), m.GetMapping()});
}

// `name`: the source's, for messages.
std::shared_ptr<const StreamedTile> Decode(const std::string& name, const TileKey& key,
                                           std::shared_ptr<const PyramidGeneration> g,
                                           std::optional<StoredBytes> bytes) {
  auto t = std::make_shared<StreamedTile>();
  t->key = key;
  const PyramidManifest& m = g->manifest();
  const float nan = std::numeric_limits<float>::quiet_NaN();
  t->range = {nan, nan};
  if (bytes) {
    t->present = true;
    t->stored_bytes = bytes->bytes.size();
    t->image = DecodeTile(m.format, bytes->bytes,
                          name + ": tile " + key.ToString() +
                              (g->version().empty() ? "" : " of version " + g->version()));
    if (t->image.channels == 1) {
      // The decoded values are what is stored: their range as float32 ones
      // (ElevationTileRange's vector loop; NaN, NaN when none is valid).
      TileFormat as_stored = m.format;
      as_stored.type = TileDataType::kFloat32;
      t->range = ElevationTileRange(as_stored, t->image.values);
    }
  }
  t->generation = std::move(g);
  return t;
}

}  // namespace

// One read of one tile, shared by every request that wants it.
struct Fetch {
  TileKey key;
  std::uint64_t seq = 0;  // arrival order among equal priorities
  double priority = 0;    // the highest of its live requests'
  bool reading = false;
  // Live requests (owned: a request nobody holds any more still ends).
  std::vector<std::shared_ptr<TileRequest::State>> waiting;
};

struct FetchOrder {
  bool operator()(const Fetch* a, const Fetch* b) const {
    if (a->priority != b->priority) return a->priority > b->priority;
    return a->seq < b->seq;
  }
};

struct TileRequest::State {
  TileKey key;
  double priority = 0;
  TileRequestStatus status = TileRequestStatus::kPending;
  std::shared_ptr<const StreamedTile> tile;
  std::string error;
  std::shared_ptr<Fetch> fetch;            // while pending (reset when it ends)
  std::weak_ptr<TileStreamer::Core> core;  // to cancel through
};

struct TileStreamer::Core {
  using Lru = internal::ByteLru<std::uint64_t, StreamedTile>;

  std::shared_ptr<TileSource> source;
  TileStreamerOptions options;
  Lru cache;

  mutable std::mutex mutex;  // everything below
  std::condition_variable work_ready, request_done, stop_cv;
  std::shared_ptr<const GenerationState> state;
  std::set<Fetch*, FetchOrder> queue;
  std::unordered_map<std::uint64_t, std::shared_ptr<Fetch>> fetches;  // queued or being read
  std::uint64_t seq = 0;
  bool stop = false;
  std::string refresh_error;
  TileStreamerStats counts;  // the counters (cache figures come from `cache`)
  std::vector<std::thread> workers;
  std::thread watcher;

  Core(std::shared_ptr<TileSource> s, const TileStreamerOptions& o)
      : source(std::move(s)), options(o), cache(o.byte_budget), state(MakeState(source->current())) {}

  static std::size_t Charge(const StreamedTile& t) {
    return kEntryOverhead + t.image.values.capacity() * sizeof(float);
  }

  // Ends `r` (locked).
  void Finish(TileRequest::State* r, TileRequestStatus status,
              std::shared_ptr<const StreamedTile> tile, const std::string& error) {
    r->status = status;
    r->tile = std::move(tile);
    r->error = error;
    r->fetch.reset();
  }

  // Re-sorts `f` in the queue after its priority changed (locked).
  void Reprioritise(Fetch* f) {
    double p = -std::numeric_limits<double>::infinity();
    for (const auto& r : f->waiting) p = std::max(p, r->priority);
    if (p == f->priority) return;
    if (f->reading) {
      f->priority = p;
      return;
    }
    queue.erase(f);
    f->priority = p;
    queue.insert(f);
  }

  void Cancel(TileRequest::State* r) {
    std::lock_guard<std::mutex> lock(mutex);
    if (r->status != TileRequestStatus::kPending) return;
    std::shared_ptr<Fetch> f = r->fetch;
    std::erase_if(f->waiting, [&](const auto& w) { return w.get() == r; });
    Finish(r, TileRequestStatus::kCancelled, nullptr, "");
    if (f->waiting.empty() && !f->reading) {
      queue.erase(f.get());
      fetches.erase(f->key.id());
      ++counts.cancelled;
    } else if (!f->waiting.empty()) {
      Reprioritise(f.get());
    }
    request_done.notify_all();
  }

  void Work() {
    std::unique_lock<std::mutex> lock(mutex);
    for (;;) {
      work_ready.wait(lock, [&] { return stop || !queue.empty(); });
      if (stop) return;
      Fetch* f = *queue.begin();
      queue.erase(queue.begin());
      f->reading = true;
      std::shared_ptr<Fetch> hold = fetches.at(f->key.id());
      std::shared_ptr<const GenerationState> g = state;
      lock.unlock();

      std::shared_ptr<const StreamedTile> tile;
      std::string error;
      std::size_t read_bytes = 0;
      const auto start = std::chrono::steady_clock::now();
      try {
        std::optional<StoredBytes> bytes = g->generation->Read(f->key);
        read_bytes = bytes ? bytes->bytes.size() : 0;
        tile = Decode(source->name(), f->key, g->generation, std::move(bytes));
      } catch (const std::exception& e) {
        error = e.what();
      }

      const double seconds =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      lock.lock();
      counts.bytes_read += read_bytes;
      counts.read_seconds += seconds;
      f->reading = false;
      if (state != g && !stop) {
        // A generation switch happened meanwhile: read it again from the
        // new one (unless nobody wants it any more).
        ++counts.reread;
        if (f->waiting.empty()) {
          fetches.erase(f->key.id());
        } else {
          queue.insert(f);
          work_ready.notify_one();
        }
        continue;
      }
      if (tile) {
        ++(tile->present ? counts.loaded : counts.absent);
        cache.Insert(f->key.id(), tile, Charge(*tile), /*miss=*/false);
      } else {
        ++counts.failed;
      }
      for (const auto& r : f->waiting) {
        Finish(r.get(), tile ? TileRequestStatus::kDone : TileRequestStatus::kFailed, tile, error);
      }
      f->waiting.clear();
      fetches.erase(f->key.id());
      request_done.notify_all();
    }
  }

  // The cached tile of the current generation (locked or not: the cache
  // has its own lock; `g` is the generation wanted).
  std::shared_ptr<const StreamedTile> Cached(const TileKey& key, const GenerationState& g,
                                             bool count) {
    std::optional<std::shared_ptr<const StreamedTile>> t = cache.Find(key.id(), count);
    if (!t || !*t || (*t)->generation != g.generation) return nullptr;
    return *t;
  }

  bool SwitchTo(std::shared_ptr<const PyramidGeneration> next) {
    std::shared_ptr<const GenerationState> s = MakeState(std::move(next));
    std::lock_guard<std::mutex> lock(mutex);
    if (state->generation == s->generation) return false;
    state = s;
    ++counts.generation_switches;
    const PyramidGeneration* now = state->generation.get();
    cache.DropIf([&](std::uint64_t, const std::shared_ptr<const StreamedTile>& t) {
      return !t || t->generation.get() != now;
    });
    return true;
  }

  void Watch() {
    const auto interval = std::chrono::duration<double>(options.refresh_interval_s);
    std::unique_lock<std::mutex> lock(mutex);
    while (!stop_cv.wait_for(lock, interval, [&] { return stop; })) {
      lock.unlock();
      std::string error;
      try {
        source->Refresh();
        SwitchTo(source->current());
      } catch (const std::exception& e) {
        error = e.what();
      }
      lock.lock();
      refresh_error = error;
    }
  }
};

// ---- TileRequest ----

namespace {

// `read(state)` under the streamer's lock, or without it once the streamer
// is gone (its workers have stopped: nothing changes the state any more).
template <typename F>
auto ReadState(const std::shared_ptr<TileRequest::State>& state, F&& read) {
  std::shared_ptr<TileStreamer::Core> core = state->core.lock();
  if (!core) return read(*state);
  std::lock_guard<std::mutex> lock(core->mutex);
  return read(*state);
}

}  // namespace

TileRequestStatus TileRequest::status() const {
  if (!state_) return TileRequestStatus::kCancelled;
  return ReadState(state_, [](const State& s) { return s.status; });
}

std::shared_ptr<const StreamedTile> TileRequest::tile() const {
  if (!state_) return nullptr;
  return ReadState(state_, [](const State& s) { return s.tile; });
}

std::shared_ptr<const StreamedTile> TileRequest::Wait() const {
  if (!state_) return nullptr;
  std::shared_ptr<TileStreamer::Core> core = state_->core.lock();
  if (!core) return state_->tile;
  std::unique_lock<std::mutex> lock(core->mutex);
  core->request_done.wait(lock, [&] { return state_->status != TileRequestStatus::kPending; });
  return state_->tile;
}

std::string TileRequest::error() const {
  if (!state_) return "";
  return ReadState(state_, [](const State& s) { return s.error; });
}

TileKey TileRequest::key() const { return state_ ? state_->key : TileKey(); }

void TileRequest::Cancel() {
  if (!state_) return;
  if (std::shared_ptr<TileStreamer::Core> core = state_->core.lock()) core->Cancel(state_.get());
}

void TileRequest::SetPriority(double priority) {
  if (!state_) return;
  std::shared_ptr<TileStreamer::Core> core = state_->core.lock();
  if (!core) return;
  std::lock_guard<std::mutex> lock(core->mutex);
  state_->priority = priority;
  if (state_->status == TileRequestStatus::kPending) core->Reprioritise(state_->fetch.get());
}

// ---- TilePin ----

TilePin::TilePin(TilePin&& o) noexcept
    : core_(std::move(o.core_)), unpin_(o.unpin_), tile_(std::move(o.tile_)), pinned_(o.pinned_) {
  o.pinned_ = false;
}

TilePin& TilePin::operator=(TilePin&& o) noexcept {
  if (this != &o) {
    Release();
    core_ = std::move(o.core_);
    unpin_ = o.unpin_;
    tile_ = std::move(o.tile_);
    pinned_ = o.pinned_;
    o.pinned_ = false;
  }
  return *this;
}

TilePin::~TilePin() { Release(); }

void TilePin::Release() {
  if (pinned_ && core_ && unpin_) unpin_(core_.get(), tile_->key.id());
  pinned_ = false;
  core_.reset();
  tile_.reset();
}

// ---- TileStreamer ----

TileStreamer::TileStreamer(std::shared_ptr<TileSource> source, const TileStreamerOptions& options) {
  if (!source) throw std::invalid_argument("TileStreamer needs a tile source, not null");
  if (options.threads < 1) {
    throw std::invalid_argument("TileStreamer needs threads >= 1, not " +
                                std::to_string(options.threads));
  }
  if (!(options.refresh_interval_s >= 0) || !std::isfinite(options.refresh_interval_s)) {
    throw std::invalid_argument("TileStreamer's refresh interval must be a finite number of "
                                "seconds >= 0");
  }
  core_ = std::make_shared<Core>(std::move(source), options);
  for (int i = 0; i < options.threads; ++i) core_->workers.emplace_back([c = core_.get()] { c->Work(); });
  if (options.refresh_interval_s > 0) core_->watcher = std::thread([c = core_.get()] { c->Watch(); });
}

TileStreamer::~TileStreamer() {
  {
    std::lock_guard<std::mutex> lock(core_->mutex);
    core_->stop = true;
    // Queued fetches end; their requests are cancelled.
    for (auto& [id, f] : core_->fetches) {
      for (const auto& r : f->waiting) {
        core_->Finish(r.get(), TileRequestStatus::kCancelled, nullptr, "");
      }
      f->waiting.clear();
    }
    core_->queue.clear();
  }
  core_->work_ready.notify_all();
  core_->stop_cv.notify_all();
  core_->request_done.notify_all();
  for (std::thread& t : core_->workers) t.join();
  if (core_->watcher.joinable()) core_->watcher.join();
}

const TileSource& TileStreamer::source() const { return *core_->source; }

std::shared_ptr<const PyramidGeneration> TileStreamer::generation() const {
  std::lock_guard<std::mutex> lock(core_->mutex);
  return core_->state->generation;
}

Body TileStreamer::body() const {
  std::lock_guard<std::mutex> lock(core_->mutex);
  return core_->state->body;
}

Mapping TileStreamer::mapping() const {
  std::lock_guard<std::mutex> lock(core_->mutex);
  return core_->state->mapping;
}

std::shared_ptr<const StreamedTile> TileStreamer::Find(const TileKey& key) const {
  std::shared_ptr<const GenerationState> g;
  {
    std::lock_guard<std::mutex> lock(core_->mutex);
    g = core_->state;
    ++core_->counts.lookups;
  }
  std::shared_ptr<const StreamedTile> t = core_->Cached(key, *g, /*count=*/false);
  if (t) {
    std::lock_guard<std::mutex> lock(core_->mutex);
    ++core_->counts.lookup_hits;
  }
  return t;
}

TileRequest TileStreamer::Request(const TileKey& key, double priority) {
  auto r = std::make_shared<TileRequest::State>();
  r->key = key;
  r->priority = priority;
  r->core = core_;
  Core& c = *core_;
  std::lock_guard<std::mutex> lock(c.mutex);
  ++c.counts.requests;
  if (std::shared_ptr<const StreamedTile> t = c.Cached(key, *c.state, /*count=*/true)) {
    ++c.counts.hits;
    c.Finish(r.get(), TileRequestStatus::kDone, std::move(t), "");
    return TileRequest(r);
  }
  auto it = c.fetches.find(key.id());
  if (it != c.fetches.end()) {
    ++c.counts.joined;
    r->fetch = it->second;
    it->second->waiting.push_back(r);
    c.Reprioritise(it->second.get());
    return TileRequest(r);
  }
  ++c.counts.fetches;
  auto f = std::make_shared<Fetch>();
  f->key = key;
  f->seq = c.seq++;
  f->priority = priority;
  f->waiting.push_back(r);
  r->fetch = f;
  c.fetches.emplace(key.id(), f);
  c.queue.insert(f.get());
  c.work_ready.notify_one();
  return TileRequest(r);
}

std::shared_ptr<const StreamedTile> TileStreamer::Get(const TileKey& key) {
  TileRequest r = Request(key, kUrgent);
  std::shared_ptr<const StreamedTile> t = r.Wait();
  if (!t) {
    const std::string error = r.error();
    throw InputError(error.empty() ? "tile " + key.ToString() + ": the streamer stopped" : error);
  }
  return t;
}

TilePin TileStreamer::Pin(const TileKey& key) {
  TilePin pin;
  pin.tile_ = Get(key);
  pin.core_ = core_;
  pin.unpin_ = [](void* core, std::uint64_t id) { static_cast<Core*>(core)->cache.Unpin(id); };
  pin.pinned_ = core_->cache.Pin(key.id());
  return pin;
}

bool TileStreamer::Refresh() {
  core_->source->Refresh();
  return core_->SwitchTo(core_->source->current());
}

std::string TileStreamer::refresh_error() const {
  std::lock_guard<std::mutex> lock(core_->mutex);
  return core_->refresh_error;
}

PyramidSample TileStreamer::Sample(double lat, double lon, std::optional<int> level) {
  PyramidSample out;
  const LatLon place{lat, lon};
  SampleMany(std::span<const LatLon>(&place, 1), std::span<PyramidSample>(&out, 1), level);
  return out;
}

void TileStreamer::SampleMany(std::span<const LatLon> places, std::span<PyramidSample> out,
                              std::optional<int> level) {
  if (places.size() != out.size()) {
    throw std::invalid_argument("SampleMany: " + std::to_string(places.size()) + " places but " +
                                std::to_string(out.size()) + " outputs");
  }
  std::shared_ptr<const GenerationState> g;
  {
    std::lock_guard<std::mutex> lock(core_->mutex);
    g = core_->state;
  }
  const PyramidManifest& m = g->generation->manifest();
  const int l = SampleLevel(m, level);
  for (std::size_t k = 0; k < places.size(); ++k) {
    out[k].location = LocatePixel(g->body, g->mapping, places[k].lat, places[k].lon, l,
                                  m.format.layout);
  }
  // Neighbouring places usually share a tile: keep the last one at hand.
  std::shared_ptr<const StreamedTile> last;
  for (std::size_t k = 0; k < places.size(); ++k) {
    const TileKey& key = out[k].location.tile;
    if (!last || last->key != key) {
      last = core_->Cached(key, *g, /*count=*/true);
      if (!last) {
        last = Get(key);
        if (last->generation != g->generation) {
          // Switched meanwhile: read this generation's tile itself.
          last = Decode(core_->source->name(), key, g->generation, g->generation->Read(key));
        }
      }
    }
    out[k] = InterpolateSample(m, out[k].location, last->present ? &last->image : nullptr);
  }
}

TileStreamerStats TileStreamer::stats() const {
  TileStreamerStats s;
  {
    std::lock_guard<std::mutex> lock(core_->mutex);
    s = core_->counts;
    s.queued = core_->queue.size();
    s.reading = core_->fetches.size() - core_->queue.size();
  }
  const internal::ByteLruStats c = core_->cache.stats();
  s.evictions = c.evictions;
  s.entries = c.entries;
  s.bytes = c.bytes;
  s.pinned_entries = c.pinned_entries;
  s.pinned_bytes = c.pinned_bytes;
  s.budget = c.budget;
  return s;
}

}  // namespace planet
