// The SAC family's networks: encoders, decoders, the DBC transition and the MLP heads, and the
// weight initialisations they and the learner use.
#include <cmath>

#include "agents/learners/common/autocast.h"
#include "agents/learners/sac/sac_init.h"
#include "agents/learners/sac/sac_learner.h"

namespace eh::agents::sac {

namespace nn = torch::nn;

// Orthogonal weights and zero biases for linear layers, as SAC-AE initialises them.
void InitLinear(nn::Module& m) {
  if (auto* lin = m.as<nn::Linear>()) {
    nn::init::orthogonal_(lin->weight);
    nn::init::zeros_(lin->bias);
  }
}

namespace {

// Every tap of `w` zero but the centre one, an orthogonal matrix over its first two dimensions
// with ReLU's gain; `bias` zero (delta-orthogonal, Xiao et al. 2018).
void DeltaOrthogonal(torch::Tensor& w, torch::Tensor& bias) {
  torch::NoGradGuard no_grad;
  const int64_t mid = w.size(2) / 2;
  auto centre = torch::empty({w.size(0), w.size(1)}, w.options());
  nn::init::orthogonal_(centre, std::sqrt(2.0));
  w.zero_();
  w.select(3, mid).select(2, mid).copy_(centre);
  nn::init::zeros_(bias);
}

}  // namespace

// Delta-orthogonal weights for convs and transposed convs, as CURL's and SAC-AE's weight_init
// do (sac_ae.py weight_init covers nn.ConvTranspose2d too, whose weight is [in, out, k, k]).
void InitConvDeltaOrthogonal(nn::Module& m) {
  if (auto* conv = m.as<nn::Conv2d>()) DeltaOrthogonal(conv->weight, conv->bias);
  if (auto* deconv = m.as<nn::ConvTranspose2d>()) DeltaOrthogonal(deconv->weight, deconv->bias);
}

// The whole kernel of every conv orthogonal over [out, in·k·k] with ReLU's gain, biases zero
// (DrQ's utils.py weight_init: nn.init.orthogonal_(m.weight.data, gain)).
void InitConvOrthogonal(nn::Module& m) {
  if (auto* conv = m.as<nn::Conv2d>()) {
    torch::NoGradGuard no_grad;
    nn::init::orthogonal_(conv->weight, std::sqrt(2.0));
    nn::init::zeros_(conv->bias);
  }
}

// Copies (tau = 1) or blends parameters of `from` into `to`, matched by registration order.
void Blend(nn::Module& to, const nn::Module& from, double tau) {
  torch::NoGradGuard no_grad;
  auto dst = to.parameters();
  auto src = from.parameters();
  for (size_t i = 0; i < dst.size(); ++i) {
    dst[i].mul_(1.0 - tau).add_(src[i], tau);
  }
}

EncoderImpl::EncoderImpl(const Shapes& s, const Hyper& h, bool tanh)
    : pixels(s.pixels), tanh_out(tanh), precision(s.pixels ? h.precision : Precision::kFp32) {
  trunk = nn::Sequential();
  if (pixels) {
    int in = s.channels;
    for (int i = 0; i < h.conv_layers; ++i) {
      trunk->push_back(nn::Conv2d(nn::Conv2dOptions(in, h.conv_filters, 3).stride(i == 0 ? 2 : 1)));
      trunk->push_back(nn::ReLU());
      in = h.conv_filters;
    }
    trunk->push_back(nn::Flatten());
    side_h = (s.height - 3) / 2 + 1 - 2 * (h.conv_layers - 1);
    side_w = (s.width - 3) / 2 + 1 - 2 * (h.conv_layers - 1);
    flat = static_cast<int64_t>(h.conv_filters) * side_h * side_w;
  } else {
    trunk->push_back(nn::Linear(s.state_dim, h.state_hidden));
    trunk->push_back(nn::ReLU());
    flat = h.state_hidden;
  }
  register_module("trunk", trunk);
  fc = register_module("fc", nn::Linear(flat, h.latent));
  norm = register_module("norm", nn::LayerNorm(nn::LayerNormOptions({h.latent})));
}

torch::Tensor EncoderImpl::features(torch::Tensor x) {
  if (pixels) x = x.to(torch::kFloat).div(255.0);
  return RunInPrecision(trunk, x, precision);
}

torch::Tensor EncoderImpl::head(torch::Tensor f) {
  auto z = norm(RunInPrecision(fc, f, precision));
  return tanh_out ? torch::tanh(z) : z;
}

torch::Tensor EncoderImpl::forward(torch::Tensor x) { return head(features(x)); }

LatentHeadImpl::LatentHeadImpl(int64_t in, int latent, bool tanh, Precision p)
    : tanh_out(tanh), precision(p) {
  fc = register_module("fc", nn::Linear(in, latent));
  norm = register_module("norm", nn::LayerNorm(nn::LayerNormOptions({latent})));
}

torch::Tensor LatentHeadImpl::forward(torch::Tensor f) {
  auto z = norm(RunInPrecision(fc, f, precision));
  return tanh_out ? torch::tanh(z) : z;
}

DecoderImpl::DecoderImpl(const Shapes& s, const Hyper& h, int64_t sh, int64_t sw)
    : filters(h.conv_filters), side_h(sh), side_w(sw), precision(h.precision) {
  fc = register_module("fc", nn::Linear(h.latent, filters * side_h * side_w));
  deconvs = nn::Sequential();
  for (int i = 0; i < h.conv_layers - 1; ++i) {
    deconvs->push_back(nn::ConvTranspose2d(nn::ConvTranspose2dOptions(filters, filters, 3)));
    deconvs->push_back(nn::ReLU());
  }
  // The encoder's first conv maps H to (H − 3) / 2 + 1 (floored); a stride-2 transposed conv
  // maps s back to 2s + 1 + output_padding, so an even side needs padding 1 (84: 41 → 84, as
  // decoder.py's output_padding=1) and an odd side none.
  const auto first_side = [](int64_t n) { return (n - 3) / 2 + 1; };
  const int64_t pad_h = s.height - (2 * first_side(s.height) + 1);
  const int64_t pad_w = s.width - (2 * first_side(s.width) + 1);
  deconvs->push_back(nn::ConvTranspose2d(
      nn::ConvTranspose2dOptions(filters, s.channels, 3).stride(2).output_padding({pad_h, pad_w})));
  register_module("deconvs", deconvs);
}

torch::Tensor DecoderImpl::forward(torch::Tensor latent) {
  auto x = torch::relu(fc(latent)).view({-1, filters, side_h, side_w});
  return RunInPrecision(deconvs, x, precision);
}

NextFrameDecoderImpl::NextFrameDecoderImpl(const Shapes& s, int latent, Precision p)
    : precision(p) {
  constexpr int64_t kFilters = 32;
  // A stride-2 transposed 3×3 conv maps n to 2n + 1 + padding; walking back from the image,
  // n = (m − 1) / 2 (floored) and padding = m − 2n − 1, in {0, 1}.
  std::array<int64_t, 3> pad_h{}, pad_w{};
  int64_t h = s.height, w = s.width;
  for (int i = 2; i >= 0; --i) {
    const int64_t nh = (h - 1) / 2, nw = (w - 1) / 2;
    pad_h[static_cast<size_t>(i)] = h - 2 * nh - 1;
    pad_w[static_cast<size_t>(i)] = w - 2 * nw - 1;
    h = nh;
    w = nw;
  }
  side_h = h;
  side_w = w;
  fc = register_module("fc", nn::Linear(latent, kFilters * side_h * side_w));
  deconvs = nn::Sequential();
  for (size_t i = 0; i < 3; ++i) {
    const int64_t out = i == 2 ? s.channels : kFilters;
    deconvs->push_back(nn::ConvTranspose2d(nn::ConvTranspose2dOptions(kFilters, out, 3)
                                               .stride(2)
                                               .output_padding({pad_h[i], pad_w[i]})));
    if (i < 2) deconvs->push_back(nn::ReLU());
  }
  register_module("deconvs", deconvs);
}

torch::Tensor NextFrameDecoderImpl::forward(torch::Tensor latent) {
  return RunInPrecision(deconvs, fc(latent).view({-1, 32, side_h, side_w}), precision);
}

GaussianTransitionImpl::GaussianTransitionImpl(int latent, int action_dim, int width) {
  fc = register_module("fc", nn::Linear(latent + action_dim, width));
  norm = register_module("norm", nn::LayerNorm(nn::LayerNormOptions({width})));
  fc_mu = register_module("fc_mu", nn::Linear(width, latent));
  fc_sigma = register_module("fc_sigma", nn::Linear(width, latent));
}

std::pair<torch::Tensor, torch::Tensor> GaussianTransitionImpl::forward(torch::Tensor x) {
  auto hidden = torch::relu(norm(fc(x)));
  // σ in (kMinSigma, kMaxSigma): bounded below so the Gaussian loss's 1/σ stays finite.
  auto sigma = kMinSigma + (kMaxSigma - kMinSigma) * torch::sigmoid(fc_sigma(hidden));
  return {fc_mu(hidden), sigma};
}

nn::Sequential Mlp(int in, int hidden, int out, int layers) {
  nn::Sequential s;
  int width = in;
  for (int i = 0; i < layers - 1; ++i) {
    s->push_back(nn::Linear(width, hidden));
    s->push_back(nn::ReLU());
    width = hidden;
  }
  s->push_back(nn::Linear(width, out));
  return s;
}

}  // namespace eh::agents::sac
