#include "matcher/weights.h"

#include <algorithm>
#include <cstring>
#include <set>

namespace cgmatch {
namespace {

torch::ScalarType TorchType(Dtype dtype) {
  switch (dtype) {
    case Dtype::kF32:
      return torch::kFloat32;
    case Dtype::kF16:
      return torch::kHalf;
    case Dtype::kBF16:
      return torch::kBFloat16;
    case Dtype::kI64:
      return torch::kInt64;
  }
  return torch::kFloat32;
}

bool IsCgmatchAddition(const std::string& name) {
  return name.find("cga_eta") != std::string::npos || name.find("learned_scale") != std::string::npos ||
         name.find("learned_bias") != std::string::npos;
}

std::string ShapeString(at::IntArrayRef shape) {
  std::string s = "[";
  for (size_t i = 0; i < shape.size(); ++i) s += (i ? ", " : "") + std::to_string(shape[i]);
  return s + "]";
}

}  // namespace

torch::Tensor ToTorch(const RawTensor& raw) {
  torch::Tensor t = torch::empty(raw.shape, torch::TensorOptions().dtype(TorchType(raw.dtype)));
  if (!raw.data.empty()) std::memcpy(t.data_ptr(), raw.data.data(), raw.data.size());
  return t;
}

RawTensor FromTorch(const torch::Tensor& tensor) {
  const torch::Tensor t = tensor.detach().contiguous().cpu();
  RawTensor raw;
  switch (t.scalar_type()) {
    case torch::kFloat32:
      raw.dtype = Dtype::kF32;
      break;
    case torch::kHalf:
      raw.dtype = Dtype::kF16;
      break;
    case torch::kBFloat16:
      raw.dtype = Dtype::kBF16;
      break;
    case torch::kInt64:
      raw.dtype = Dtype::kI64;
      break;
    default:
      throw SafetensorsError(std::string("cannot store tensors of type ") + c10::toString(t.scalar_type()));
  }
  raw.shape.assign(t.sizes().begin(), t.sizes().end());
  raw.data.resize(static_cast<size_t>(t.numel()) * t.element_size());
  if (!raw.data.empty()) std::memcpy(raw.data.data(), t.data_ptr(), raw.data.size());
  return raw;
}

LoadReport LoadWeights(torch::nn::Module& module, const SafetensorsFile& file, const std::string& source,
                       bool allow_unused, const std::vector<std::string>& keep_initial) {
  torch::NoGradGuard no_grad;
  LoadReport report;
  std::set<std::string> used;
  auto skipped = [&](const std::string& name) {
    return std::any_of(keep_initial.begin(), keep_initial.end(),
                       [&](const std::string& prefix) { return name.rfind(prefix, 0) == 0; });
  };
  auto load = [&](const std::string& name, torch::Tensor& target) {
    if (skipped(name)) {
      report.kept_initial.push_back(name);
      return;
    }
    const auto it = file.tensors.find(name);
    if (it == file.tensors.end()) {
      if (IsCgmatchAddition(name)) {
        report.kept_initial.push_back(name);
        return;
      }
      throw SafetensorsError(source + ": tensor '" + name + "' is missing");
    }
    const torch::Tensor value = ToTorch(it->second);
    // libtorch keeps BN's num_batches_tracked as [1] where PyTorch has a scalar [].
    const bool scalars = value.numel() == 1 && target.numel() == 1 && value.dim() <= 1 && target.dim() <= 1;
    if (value.sizes() != target.sizes() && !scalars) {
      throw SafetensorsError(source + ": tensor '" + name + "' has shape " + ShapeString(value.sizes()) +
                             ", the model expects " + ShapeString(target.sizes()));
    }
    const bool integer_target = target.scalar_type() == torch::kInt64;
    if (integer_target != (value.scalar_type() == torch::kInt64)) {
      throw SafetensorsError(source + ": tensor '" + name + "' has dtype " + DtypeName(it->second.dtype) +
                             ", the model expects " + c10::toString(target.scalar_type()));
    }
    // A NaN or infinite weight makes every output NaN and every pair silently match
    // nothing; refuse the file instead.
    if (value.is_floating_point() && !torch::isfinite(value).all().item<bool>()) {
      throw SafetensorsError(source + ": tensor '" + name + "' holds NaN or infinite values");
    }
    target.copy_(value.to(target.scalar_type()).reshape(target.sizes()));
    used.insert(name);
  };
  for (auto& item : module.named_parameters()) load(item.key(), item.value());
  for (auto& item : module.named_buffers()) load(item.key(), item.value());
  for (const auto& [name, tensor] : file.tensors) {
    if (used.count(name) || skipped(name)) continue;
    if (!allow_unused) throw SafetensorsError(source + ": tensor '" + name + "' is not part of this model");
    report.unused.push_back(name);
  }
  return report;
}

LoadReport LoadWeights(torch::nn::Module& module, const std::string& path, bool allow_unused) {
  return LoadWeights(module, ReadSafetensors(path), path, allow_unused);
}

void SaveWeights(const torch::nn::Module& module, const std::string& path,
                 const std::map<std::string, std::string>& metadata) {
  SafetensorsFile file;
  file.metadata = metadata;
  for (const auto& item : module.named_parameters()) file.tensors[item.key()] = FromTorch(item.value());
  for (const auto& item : module.named_buffers()) file.tensors[item.key()] = FromTorch(item.value());
  WriteSafetensors(path, file);
}

}  // namespace cgmatch
