// Self-calibration of offsets while running (Horn 2022 sec. 14's question, and the bootstrapping of
// Horn's 2020 observation-model paper): offsets per (OUI, sub-band, mode) that the site does not
// give are learned from the ranges themselves, in two phases.
//
//  1. Initialisation, without any position: a one-sided key starts from its prior (SIFS, c x 16 us
//     / 2 = 2398 m, plus a typical vendor excess) and collects ranges without using them (two-sided
//     keys start from 0 m, which is close enough to use at once, and go straight to learning).
//     Once it has enough, its offset is the maximum of the marginal likelihood with the device
//     anywhere on the free floor: p(y | o) = sum over distances d of w_a(d) p(y - o | d), w_a the
//     distribution of distances from the free cells to the AP. The search covers 0..3000 m, so an
//     AP far from the prior (a 450 m one) is found; one more than `mismatch_m` from the prior is
//     marked as a gross mismatch (re-initialised from the data). That mixture gives each range a
//     place of its own, while a walk keeps to part of the floor, so a one-sided floor start is
//     then made jointly: every one-sided key heard in the last `joint_epochs` epochs is estimated
//     with it, each epoch's ranges (of every key) from one place of a 4 m lattice of the free
//     floor (coarser on a very large one). The likelihood is the product over epochs of the mean
//     over places of the product of the epoch's densities, under the one-sided model with its
//     spread held at sigma0 for every distance: with a spread that grows with the distance, the
//     mean over places favours places near the APs (shorter distances: offsets too high). It is
//     maximised by coordinate ascent, all offsets moved together first, since one-sided offsets are
//     confounded in that direction, the first round as far as the floor's farthest distance from
//     an AP (as far as the floor mixture can be off), and made again every 20 epochs for
//     `joint_epochs` epochs after the first floor start, for the keys started in them. Each start
//     also fits all its epochs to one place (a device standing still, whose epochs that product
//     over places misreads), and takes those offsets if the epochs are likelier with them under a
//     walk over the lattice (the still start). A key first heard later starts from whole epochs
//     too, with the others held. If enough of the collected ranges came while the filter already
//     had confident fixes (from other keys), the initial offset is instead the maximum-likelihood
//     one given those fixes, searched within 150 m of the ranges' median of range minus distance
//     (which a 450 m AP's ranges also point to): the floor is only for the very start, and only
//     for keys heard from many APs (a few APs the walk stays near, or far from, would bias it). A
//     new offset is uncertain: its ranges' likelihoods are widened by its sd (30 m after a floor
//     initialisation, 10 m after one from fixes), which shrinks as learning's steps get small, so
//     a wrong start cannot drag the filter while the other keys correct it.
//  2. Learning (EM with the filter's own estimate as the truth): every range that arrives while the
//     previous fix is confident becomes a (range, estimated distance) sample; every `refit_every`
//     samples the key's offset moves towards the maximum-likelihood offset of its recent samples
//     under the observation model, by at most `max_step_m`. The model's outlier floor makes each
//     fit robust, the window bounds memory, and the bounded step keeps a bad stretch of fixes from
//     dragging it far.
#ifndef RTTLOC_CORE_SELF_CALIBRATION_H_
#define RTTLOC_CORE_SELF_CALIBRATION_H_

#include <Eigen/Core>
#include <cstdint>
#include <deque>
#include <map>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "core/grid_map.h"
#include "core/observation_model.h"
#include "core/offsets.h"
#include "core/result.h"
#include "core/site.h"

namespace rttloc::core {

struct SelfCalibrationOptions {
  bool enabled = true;
  double one_sided_prior_m = kSifsOffsetM + 220.0;  // SIFS plus a typical vendor excess
  size_t init_samples = 60;                         // ranges collected before a key's first offset
  // Initialising without positions assumes the device could be anywhere on the floor, which holds
  // on average over many APs only: a key seen from fewer APs waits for fixes (made by other keys)
  // unless it has collected `floor_init_patience` times its initial samples with none.
  size_t floor_init_min_aps = 5;
  size_t floor_init_patience = 4;
  double mismatch_m = 300.0;  // an initial offset this far from the prior is a gross mismatch
  // Learn only from fixes at least this confident (68% radius), and at most this old. 5 m and 1 s
  // left a NIC ranging once a second, or slower, learning nothing from fixes at a site without
  // offsets: its fixes' radius stays wider, and its last fix is a second old or more (BENCHMARKS,
  // "A NIC that ranges slowly").
  double max_fix_accuracy_m = 8.0;
  double max_fix_age_s = 2.0;
  size_t refit_every = 20;  // new samples between refits
  // Samples kept per key. The error of a fix-based sample depends on where the device is, so a
  // window that covers more of the walk averages more of it out: 3000 samples (two and a half
  // minutes of the busiest key) left the main vendor's offsets up to 2.1 m from the fit against the
  // truth of the same 20-minute walk, 30000 within 0.4 m (docs/models.md section 7).
  size_t window = 30000;
  double max_step_m = 5.0;  // largest change of an offset per refit
  // How uncertain a learned offset is taken to be (its ranges' likelihoods are widened by it):
  // after an initialisation without positions, with positions, and at least ever.
  double floor_init_sd_m = 30.0;
  double fix_init_sd_m = 10.0;
  double min_sd_m = 0.5;
  bool refine_site_offsets = false;  // the site's offsets are a survey's: keep them
  // Epochs a joint floor start looks back on, and for which it is repeated (0: each key alone).
  size_t joint_epochs = 240;

  Result<void> Validate() const;
};

enum class OffsetSource { kSite, kPrior, kInitialised, kLearned, kRestored };
std::string_view OffsetSourceName(OffsetSource source);  // "site", "prior", ...
Result<OffsetSource> ParseOffsetSource(std::string_view name);

// Past this many places an offset's place doubt (MaxFixAccuracyMeters / 10: 0.8 m by default) is
// near its least doubt (0.5 m).
inline constexpr size_t kMostOffsetPlaces = 100;

struct LearnedOffset {
  OffsetKey key;
  double offset_m = 0.0;
  size_t n = 0;  // ranges that informed it
  OffsetSource source = OffsetSource::kPrior;
  bool mismatch = false;  // initialised far from the prior
  double sd_m = 0.0;      // how uncertain it still is (0 for the site's)
  // The 10 m cells of the floor (kClusterCellM) where the fixes it learned from were, up to
  // kMostOffsetPlaces: how many places its samples average the fixes' errors over (see
  // SelfCalibrator::OffsetInUse::place_doubt_m).
  size_t places = 0;
};

// A restored or site offset that its first ranges contradicted, and what they say instead.
struct StaleOffset {
  OffsetKey key;
  double offset_m = 0.0;    // as restored or given, or as refined since
  double estimate_m = 0.0;  // from the first ranges
  size_t ranges = 0;        // the ranges it was checked against
  bool from_site = false;
  bool kept = false;  // a site offset not refined ([Calibration] RefineSiteOffsets=no) stays
};
// "the restored offset of a0:b1:c2 2g4 one_sided (2720.4 m) is 150.0 m from what its first 60
// ranges say (2570.4 m): learning it again from there"; for a site offset kept, "... kept, since
// [Calibration] RefineSiteOffsets=no: is the site file's offset out of date?"
std::string StaleOffsetMessage(const StaleOffset& stale);

// A key's offset as it changed: at its first estimate, at each refit, and when a restored or site
// offset its first ranges contradicted was replaced.
struct OffsetChange {
  double t_s = 0.0;  // of the epoch that changed it
  LearnedOffset offset;
  bool first = false;       // the key's first offset
  bool from_fixes = false;  // a first or replacing estimate fitted to fixes, not to the floor
  double prior_m = 0.0;     // where the key started
};
// "the first offset of a0:b1:c2 2g4 one_sided is 2570.7 m (doubt 30.0 m), from 60 ranges with
// the device anywhere on the floor"; a gross mismatch adds "; 2161.1 m from the prior (2618.3 m):
// a gross mismatch (an AP of another make, or a firmware of its own?)".
std::string FirstOffsetMessage(const OffsetChange& change);

// One successful range of an epoch, raw.
struct ObservedRange {
  OffsetKey key;
  int ap_index = 0;
  double measured_m = 0.0;
};

// The position the filter believed in before an epoch.
struct PriorFix {
  double t_s = 0.0;
  Eigen::Vector2d position_m = Eigen::Vector2d::Zero();
  double z_m = 0.0;  // absolute device height
  double accuracy_m = 0.0;
};

class SelfCalibrator {
 public:
  // `one_sided` and `two_sided` must outlive the calibrator.
  SelfCalibrator(const Site& site, const GridMap& map, const SelfCalibrationOptions& options,
                 const OneSidedModel& one_sided, const ObservationModel& two_sided);

  struct OffsetInUse {
    double offset_m = 0.0;
    double sd_m = 0.0;
    // How far a one-sided offset learned from fixes may be off for want of places: a fix
    // confident enough to learn from may be `max_fix_accuracy_m` off, and at one place that error
    // goes into the offset whole (a device standing still at a site without offsets), so this is
    // max_fix_accuracy_m / sqrt(places). 0 for the site's offsets, for keys not learned from fixes
    // and for two-sided keys, whose fixes are a metre or so off, not the gate's 8 m.
    double place_doubt_m = 0.0;
  };
  // The offset to subtract now and its uncertainty: the site's, or a learned one once initialised;
  // nullopt while a one-sided key is still collecting ranges (its ranges are then not used).
  std::optional<OffsetInUse> Offset(const OffsetKey& key) const;

  // Feeds one epoch's successful ranges; `prior` is the fix from before the epoch (nullopt if
  // none).
  void Observe(double t_s, const std::vector<ObservedRange>& ranges,
               const std::optional<PriorFix>& prior);

  // Every key seen or given, in key order.
  std::vector<LearnedOffset> Offsets() const;
  // Takes offsets persisted by an earlier run: they are used at once and keep learning. A restored
  // offset stands in for the samples it was learned from (`n`, at most a window) for as long as
  // the window would still hold them, so that a restart changes what is learned no more than a
  // run that never stopped. Keys the site fixes are ignored.
  // A restored one-sided offset is checked once its first `init_samples` ranges have come, by
  // estimating the offset afresh from them as a first start would; one more than twice that
  // estimate's uncertainty away is stale (the NIC or the AP's firmware changed) and is replaced by
  // the estimate, forgetting the samples it stood for. A check made without fixes (from the
  // floor, 30 m of doubt) is repeated from fixes once the filter has them (10 m), and so is one
  // from fixes of fewer than three clusters (one AP near one place), which has the floor's doubt.
  void Restore(const std::vector<LearnedOffset>& offsets);
  // The site's one-sided offsets are checked the same way; one found stale is replaced only if
  // the site's offsets are refined (`refine_site_offsets`), else kept and reported.
  // The restored or site offsets found stale since the last call.
  std::vector<StaleOffset> TakeStaleOffsets();
  // The offsets' changes since the last call, oldest first (left untaken, the older half goes
  // at 65536).
  std::vector<OffsetChange> TakeChanges();

 private:
  struct Sample {
    double measured_m;
    float distance_m;  // from the prior fix; negative while initialising (unknown)
    int32_t ap_index;
    int32_t cell = -1;  // the fix's 10 m cell, an index into KeyState::cells (-1: no fix)
  };
  // One 10 m cell's learning samples: how many, and their table (see KeyState::nll_size).
  struct CellNll {
    size_t samples = 0;
    std::vector<double> nll;
  };
  struct KeyState {
    LearnedOffset learned;
    std::deque<Sample> samples;
    size_t since_refit = 0;
    bool usable = false;  // its ranges may go into the filter
    // The learning samples' negative log-likelihood at offsets nll_low_m + k * kNllStepM, one
    // table per cell of nll_size entries, kept up to date as samples come and go, so that a refit
    // costs no more than an epoch's ranges (a refit over the whole window took 37 ms). A cell's
    // samples share the place's excess, so a refit weighs a cell as at most the window's mean
    // samples per cell. nll_size is 0 until the first refit builds the tables.
    std::map<std::pair<int, int>, int32_t> cell_of;
    std::vector<CellNll> cells;
    size_t nll_size = 0;
    double nll_low_m = 0.0;
    // A restored offset and how many samples it stands for (0: none restored).
    double restored_offset_m = 0.0;
    size_t restored_samples = 0;
    // A restored or site offset being checked, and the first ranges (with distances when known).
    // A check from the floor alone can only find a gross error: one from fixes follows it, on
    // ranges with fixes only.
    bool checking = false;
    bool floor_checked = false;
    bool from_site = false;  // the site gave it (it may have been refined since)
    std::deque<Sample> first_ranges;
    bool joint = false;  // started from the floor while joint starts are made: takes them
    // How many places (10 m cells) its window's samples average over, up to kMostOffsetPlaces
    // (CountPlaces), and a restored offset's count of them.
    size_t places = 0;
    size_t restored_places = 0;
  };
  // A one-sided range of a recent epoch, with or without an offset yet.
  struct EpochRange {
    OffsetKey key;
    int32_t ap_index;
    double measured_m;
  };
  struct RecentEpoch {
    double t_s;
    std::vector<EpochRange> ranges;
  };
  // A range of the joint start: its key (an index into the keys the start fits), AP and value.
  struct JointRange {
    size_t key;
    int32_t ap_index;
    double measured_m;
  };
  struct InitialEstimate {
    double offset_m;
    double sd_m;
    bool from_fixes;  // rather than from the floor
  };
  // How many clusters of samples with a distance (one AP, near one place) `samples` holds.
  static size_t FixClusters(const std::deque<Sample>& samples);
  // A first offset from ranges collected without it, or nullopt while it should wait for fixes.
  std::optional<InitialEstimate> EstimateInitial(RangingMode mode,
                                                 const std::deque<Sample>& samples);
  // The prior of a key never seen: usable at once for two-sided keys.
  LearnedOffset PriorOffset(const OffsetKey& key) const;

  const ObservationModel& ModelFor(RangingMode mode) const;
  double Prior(const OffsetKey& key) const;
  void Initialise(KeyState& state);
  void CheckFirstRanges(KeyState& state);
  // Makes `estimate`, from `ranges` ranges, the key's offset, as initialised; its table is rebuilt
  // at the next refit.
  void Adopt(KeyState& state, const InitialEstimate& estimate, size_t ranges) const;
  void NoteChange(const KeyState& state, bool first, bool from_fixes);
  void Refit(KeyState& state);
  // Adds `sign` times the sample's negative log-likelihood to table entries [first, last).
  void AddToNll(KeyState& state, const Sample& sample, double sign, size_t first,
                size_t last) const;
  void AddToNll(KeyState& state, const Sample& sample, double sign) const {
    AddToNll(state, sample, sign, 0, state.nll_size);
  }
  // The cell index of a fix at `fix_m`, made when new.
  static int32_t CellOf(KeyState& state, const Eigen::Vector2d& fix_m);
  // Counts a learning sample in (sign 1) or out (-1) of its cell, whose table starts empty.
  static void CountInCell(KeyState& state, const Sample& sample, int sign);
  static void ClearNll(KeyState& state);
  // Centres the table on `centre_m`, keeping the entries it already has.
  void RecentreNll(KeyState& state, double centre_m) const;
  double RefitReachM() const;
  // How many of a restored offset's samples a window that never stopped would still hold.
  size_t RestoredWeight(const KeyState& state) const;
  // The window's mean of samples per occupied cell: the most a cell weighs in a refit.
  static double CellCap(const KeyState& state);
  // The effective number of places (cells) of the window's samples, into state.places and the
  // offset's: at a key's first learning sample and at each refit. Returns the CellCap it used.
  double CountPlaces(KeyState& state) const;
  double PlaceDoubt(const KeyState& state) const;
  // Density of a corrected range with the device anywhere on the free floor, per AP and mode.
  const std::vector<float>& FloorMixture(int ap_index, RangingMode mode);
  // The maximum-likelihood offset of `ranges` under their floor mixtures.
  double FloorMixtureEstimate(RangingMode mode, const std::deque<Sample>& ranges);
  // The joint floor start over the recent epochs: the offsets of the keys it moves (those with
  // enough recent ranges that are starting, `starting`, or were started jointly; the others
  // stay), from `starting_m` for the key starting and the keys' offsets or floor mixtures. With
  // `hold_others`, only `starting` moves, against the keys that have offsets.
  std::map<OffsetKey, double> JointOffsets(const OffsetKey* starting, double starting_m,
                                           bool hold_others = false);
  bool JointStartsOpen() const;
  void RecordEpoch(const std::vector<ObservedRange>& ranges);
  void RepeatJointStart();
  // Gives the jointly started keys (bar `starting`, which is being adopted) their joint offsets.
  void TakeJointOffsets(const std::map<OffsetKey, double>& joint, const OffsetKey* starting);
  void BuildFitTable();
  // -log of the constant-spread density of a corrected range at distance bin `bin`.
  double FitNll(double corrected_m, uint32_t bin) const;
  // The still start: the offsets with the device at one place through every one of `epochs`, the
  // place the one (of the lattice, then of a finer grid round the best) where the `moved` keys'
  // own best offsets, the others' `offsets`, leave the least negative log-likelihood.
  std::vector<double> StillOffsets(const std::vector<std::vector<JointRange>>& epochs,
                                   const std::vector<double>& offsets,
                                   const std::vector<bool>& moved) const;
  // Each lattice place's neighbours on its level (within kNeighbourSpacings of the spacing), for
  // WalkNll; made at the first joint start, since only those need them.
  void FindLatticeNeighbours();
  // -log of the likelihood of `epochs` (made at `times_s`) with `offsets` and the device walking
  // over the lattice (between epochs it stays, or steps to a neighbouring place with the chance
  // that a walker crosses the spacing in the time between them), by the forward algorithm from a
  // uniform start.
  double WalkNll(const std::vector<std::vector<JointRange>>& epochs,
                 const std::vector<double>& times_s, const std::vector<double>& offsets) const;
  // product[q] *= the constant-spread density of a corrected range from `ap_index` at places[q].
  void MultiplyFit(int ap_index, double corrected_m, std::span<const uint32_t> places,
                   std::span<double> product) const;

  const GridMap* map_;
  SelfCalibrationOptions options_;
  const OneSidedModel* one_sided_;
  const ObservationModel* two_sided_;
  std::vector<Eigen::Vector3d> ap_positions_m_;  // absolute
  std::map<OffsetKey, KeyState> keys_;
  std::map<std::pair<int, RangingMode>, std::vector<float>> mixtures_;
  std::vector<StaleOffset> stale_offsets_;
  // The joint floor start's: the recent epochs' one-sided ranges and times, the epochs observed and
  // the one of the first floor start (0: none yet), the free floor's lattice, and the one-sided
  // density of constant spread: [corrected range step][distance bin], and off that table.
  std::deque<RecentEpoch> recent_epochs_;
  uint64_t epochs_ = 0;
  uint64_t first_floor_start_epoch_ = 0;
  std::vector<Eigen::Vector3d> lattice_m_;
  double lattice_spacing_m_ = 0.0;
  std::vector<std::vector<uint32_t>> lattice_neighbours_;  // per place, on its level
  double farthest_m_ = 0.0;                                // from an AP to a place of the lattice
  size_t distance_bins_ = 0;
  std::vector<float> fit_table_;
  std::vector<float> fit_nll_;  // -log of fit_table_, floored
  float fit_floor_ = 0.0f;
  std::vector<std::vector<uint32_t>> lattice_bins_;  // per AP, per lattice place
  double now_s_ = 0.0;                               // of the epoch being observed
  std::vector<OffsetChange> changes_;
};

}  // namespace rttloc::core

#endif  // RTTLOC_CORE_SELF_CALIBRATION_H_
