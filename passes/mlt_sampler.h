// Primary sample space (Kelemen, Szirmay-Kalos, Antal and Csonka 2002): a Sampler whose
// numbers are the state of a Markov chain, an unbounded vector of values in [0, 1) that the
// chain mutates. A proposal is a large step (every value redrawn uniformly) with probability
// --large-step-probability, else a small step (every value moved by a Gaussian of deviation
// --mutation-sigma, wrapped around [0, 1)). Values are mutated lazily, when the path sampler
// reads them: a value last brought up to date n accepted proposals ago has had n small steps,
// one Gaussian of deviation sigma sqrt(n); one that an accepted large step has passed since is
// redrawn first. A rejected proposal restores the values it changed, and does not count.
// A value never read before is uniform (the target does not depend on it).
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "core/rng.h"
#include "core/sampler.h"

namespace caustic {

class PrimarySampleSpace final : public Sampler {
 public:
  /// sigma in (0, 1), large in [0, 1]; the mutations draw from the stream of `seed`.
  PrimarySampleSpace(float sigma, float large_step_probability, uint64_t seed);

  /// Draws the mutations from another stream from now on (a chain that starts from a
  /// reproduced bootstrap sample continues with its own randomness).
  void reseed(uint64_t seed);
  /// Gives value `dim` of the current state, before it is first read (the bootstrap's
  /// stratified film positions); later proposals mutate it like any other.
  void preset(uint32_t dim, float x);
  /// Begins a proposal: a large step with the large-step probability, else a small one.
  void begin_proposal();
  bool large_step() const { return large_; }
  void accept();
  void reject();

  void start(uint32_t, uint32_t, uint64_t) override { dim_ = 0; }
  void seek(uint32_t dim) override { dim_ = dim; }
  float next_1d() override { return value(dim_++); }
  Vec2 next_2d() override {
    const float a = value(dim_), b = value(dim_ + 1);
    dim_ += 2;
    return {a, b};
  }
  std::unique_ptr<Sampler> clone() const override {
    return std::make_unique<PrimarySampleSpace>(*this);
  }

 private:
  struct Value {
    float x = 0;
    bool drawn = false;     // read at least once
    uint64_t modified = 0;  // the proposal that last brought x up to date
    float backup = 0;       // x, drawn and modified before the current proposal changed them
    bool backup_drawn = false;
    uint64_t backup_modified = 0;
  };
  float value(uint32_t dim);
  float normal();

  float sigma_, large_probability_;
  Pcg32 rng_;
  std::vector<Value> values_;
  uint64_t proposal_ = 0;    // the current proposal (accepted ones only count)
  uint64_t last_large_ = 0;  // the last accepted large step
  bool large_ = true;        // the initial state: every value uniform
  uint32_t dim_ = 0;
};

}  // namespace caustic
