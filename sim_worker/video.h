#pragma once
// Videos and contact sheets of rendered episodes (OpenCV), so a person can see what happened.
#include <cstdint>
#include <string>
#include <vector>

namespace fdp::sim {

// Frame rate of a film of an episode: half real time, so a person can follow it.
double film_fps();
// frames: n x height x width x 3 RGB, top-down rows. The mp4 (mp4v) as bytes.
std::vector<uint8_t> encode_video(const std::vector<uint8_t>& frames, int width, int height,
                                  double fps);
// The same, written atomically to `path`.
void write_video(const std::string& path, const std::vector<uint8_t>& frames, int width, int height,
                 double fps);
// A grid of `count` evenly spaced frames (with their step numbers) written as PNG.
void write_contact_sheet(const std::string& path, const std::vector<uint8_t>& frames, int width,
                         int height, int count = 8, int columns = 4);
// Every frame in a grid, each captioned with its label (labels.size() == number of frames).
void write_labelled_sheet(const std::string& path, const std::vector<uint8_t>& frames, int width,
                          int height, const std::vector<std::string>& labels, int columns);

}  // namespace fdp::sim
