"""cgmatch as a dense matcher of hloc (`match_dense`), next to hloc's LoFTR.

Register it once per process, then name it in a match_dense configuration:

    import cgmatch_hloc; cgmatch_hloc.register()
    conf = {**match_dense.confs["loftr_aachen"], "model": {"name": "cgmatch"}}
    conf["preprocessing"] = cgmatch_hloc.PREPROCESSING
    match_dense.main(conf, pairs, image_dir, export_dir)

`register()` makes this module importable as `hloc.matchers.cgmatch` (where hloc's
`dynamic_load` looks), without writing into the hloc checkout. The network gets the images
as hloc preprocesses them; with PREPROCESSING (no resize by hloc, grayscale) it sees the
same pixels as `cgmatch match` and resizes them itself (resize_max, multiples of 32), so the
raw matches equal the CLI's.
"""
import importlib.util
import sys

# hloc's preprocessing that hands the images to cgmatch unchanged: cgmatch resizes them
# itself, as `cgmatch match` does (hloc's resize would resample them a second time).
PREPROCESSING = {"grayscale": True, "resize_max": None, "dfactor": 1}

_MODULE = "hloc.matchers.cgmatch"


def register():
    """Make `hloc.matchers.cgmatch` importable (hloc must be importable already)."""
    if _MODULE in sys.modules:
        return sys.modules[_MODULE]
    import hloc.matchers  # noqa: F401  (the package must exist before its child)

    spec = importlib.util.spec_from_file_location(_MODULE, __file__)
    module = importlib.util.module_from_spec(spec)
    sys.modules[_MODULE] = module
    spec.loader.exec_module(module)
    return module


if __name__ == _MODULE:
    import torch
    from hloc.utils.base_model import BaseModel

    import cgmatch

    class CgMatch(BaseModel):
        default_conf = {
            "weights": "",  # '' : the shipped weights; 'random' for tests.
            "config": "",
            "resize_max": 1024,
            "num_threads": 0,
            "match_threshold": -1.0,
            "max_num_matches": -1,
            "subpixel": "",
            "refinement": "",
            "rotations": [0],
            "min_fine_confidence": 0.0,
            "scale_search": [],  # [] : the weights' metadata; [1]: off; e.g. [1.4, 2].
            "scale_search_every_pair": False,
        }
        required_inputs = ["image0", "image1"]

        def _init(self, conf):
            self.net = cgmatch.Matcher(**{k: conf[k] for k in self.default_conf})

        def _forward(self, data):
            def gray(image):  # hloc's batch: (1, 1, H, W) floats in [0, 1].
                return image[0, 0].detach().cpu().numpy()

            pred = self.net.match(gray(data["image0"]), gray(data["image1"]))
            return {k: torch.from_numpy(pred[k]) for k in ("keypoints0", "keypoints1", "scores")}
