// Model weights <-> safetensors files, by the official parameter names. Every tensor of
// the model must be in the file with the right shape (a clear error names the tensor);
// the parameters cgmatch adds to ELoFTR (η, the learned confidence variant) may be absent
// so that converted official checkpoints load, and then keep their initial values.
#pragma once

#include <torch/torch.h>

#include <string>
#include <vector>

#include "matcher/safetensors.h"

namespace cgmatch {

torch::Tensor ToTorch(const RawTensor& raw);
RawTensor FromTorch(const torch::Tensor& tensor);

struct LoadReport {
  std::vector<std::string> kept_initial;  // Model tensors absent from the file (cgmatch additions).
  std::vector<std::string> unused;        // File tensors the model does not have.
};

// Throws SafetensorsError naming the tensor on a missing tensor, a shape or dtype mismatch,
// or (unless allow_unused) a tensor the model does not have. Model tensors whose names start
// with one of `keep_initial` are not loaded (a module resized since the file was written);
// the file's tensors under those prefixes are ignored.
LoadReport LoadWeights(torch::nn::Module& module, const SafetensorsFile& file, const std::string& source,
                       bool allow_unused = false, const std::vector<std::string>& keep_initial = {});
LoadReport LoadWeights(torch::nn::Module& module, const std::string& path, bool allow_unused = false);

void SaveWeights(const torch::nn::Module& module, const std::string& path,
                 const std::map<std::string, std::string>& metadata = {});

}  // namespace cgmatch
