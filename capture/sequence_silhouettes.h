// Silhouettes of a whole sequence folder: background models per camera (plate, temporal, or
// both), the per-frame colour test, clean-up and agreement between cameras on all cameras in
// parallel, and masks written as <out>/<camera>/<frame:06d>.png. (The tracker makes its distance
// transforms from the masks it reads: capture/silhouette.h DistanceTransforms.)
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "capture/silhouette.h"
#include "core/calibration.h"

namespace mocap {

enum class SilhouetteMethod {
  kColour,  // brightness/chromaticity test against the background model (ours)
  kMog2,    // OpenCV's MOG2, trained on the background frames, then frozen (the baseline)
};

// Reads a silhouette config (configs/silhouettes.json: the SilhouetteOptions fields, plus
// "method", "use_plates", "use_temporal"; absent keys keep their defaults);
// unknown keys and bad values are InputErrors naming the file and key.
struct SequenceSilhouetteOptions;
SequenceSilhouetteOptions ReadSilhouetteOptions(const std::filesystem::path& path);

// "colour" or "mog2"; throws InputError naming `where` for anything else.
SilhouetteMethod ParseSilhouetteMethod(const std::string& text, const std::string& where);

struct SequenceSilhouetteOptions {
  SilhouetteOptions silhouette;
  SilhouetteMethod method = SilhouetteMethod::kColour;
  // Use background/<camera>.* plates when present, and a temporal model over the sequence.
  bool use_plates = true;
  bool use_temporal = true;
  // Frames [first, first + count) (count 0: to the end).
  int first_frame = 0;
  int frame_count = 0;
  int threads = 0;  // 0: one per core
  bool Check() const;  // logs each violated constraint and returns false
};

struct CameraSilhouetteStats {
  std::string name;
  int frames = 0;            // masks written
  int frames_missing = 0;    // frames the camera could not deliver (no mask written)
  double foreground_fraction = 0;  // mean share of the image marked as the person
  // Against reference masks (the sequence's own masks/, for rendered sequences): mean IoU, and
  // frames compared (0 when there were none).
  double mean_iou = 0;
  int iou_frames = 0;
  std::string background;    // which background model was used: "plate", "temporal", "plate+temporal"
};

struct SequenceSilhouetteStats {
  std::vector<CameraSilhouetteStats> cameras;
  int frames = 0;
  // Per frame, medians over frames: decoding (all cameras), then silhouettes (colour test,
  // clean-up and agreement, all cameras in parallel), in milliseconds.
  double read_ms_per_frame = 0;
  double silhouette_ms_per_frame = 0;
  double background_seconds = 0;  // building the background models
  double total_seconds = 0;
  // Mean IoU over all cameras and frames compared (0 when no reference).
  double mean_iou = 0;
};

// Makes the masks of `sequence` (its calibration.toml names the cameras; their videos or image
// folders give the frames) into `out` (<out>/<camera>/<frame:06d>.png, each written
// atomically). When `reference_masks` is not empty and holds a camera's masks, they are
// compared with the new ones (IoU). Throws InputError naming the file for a missing
// calibration, a camera without frames, or an unreadable plate.
SequenceSilhouetteStats ExtractSequenceSilhouettes(const std::filesystem::path& sequence,
                                                   const SequenceSilhouetteOptions& options,
                                                   const std::filesystem::path& out,
                                                   const std::filesystem::path& reference_masks);

}  // namespace mocap
