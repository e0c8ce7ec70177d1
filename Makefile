# dlvins: the two set-up commands (`make demo`, `make test`) and the rest.
BUILD_DIR ?= build/release
JOBS ?= $(shell nproc)
CMAKE_FLAGS ?=
CTEST_FLAGS ?=

.PHONY: all deps configure build demo test bench paper clean format

all: build

deps:
	scripts/install-deps.sh

configure: deps
	cmake -S . -B $(BUILD_DIR) -G Ninja -DCMAKE_BUILD_TYPE=Release $(CMAKE_FLAGS)

build: configure
	cmake --build $(BUILD_DIR) -j $(JOBS)

# The main job on the built-in default.
demo: build
	$(BUILD_DIR)/dlvins demo --out build/demo

# Everything the test suite needs, then all tests.
test: build
	cd $(BUILD_DIR) && ctest --output-on-failure -j $(JOBS) $(CTEST_FLAGS)

# The paper's tables and figures in one go: sweeps over every front-end x mode x sequence (the
# real clip and six simulated ones) and the keypoint-cap ablation, then reports and plots into
# build/paper (tools/paper.sh: PAPER_JOBS, PAPER_DATASETS, PAPER_FLAGS, PAPER_ENGINE). Resumable.
paper: build
	tools/paper.sh $(BUILD_DIR) build/paper

# Benchmarks print figures; targets live here, not in unit tests.
bench: build
	$(BUILD_DIR)/bench/render_bench --benchmark_min_time=0.5
	$(BUILD_DIR)/bench/frontend_bench
	@echo "== PNG decoding of the clip's images: OpenCV's imread vs ours (libdeflate)"
	$(BUILD_DIR)/bench/decode_bench
	@if [ -d ../shared/data/euroc_MH_01_easy_clip/mav0/cam0/data ]; then \
	  echo "== XFeat keypoints on EuRoC cam0 (752x480, 400 frames, 256 keypoints, no descriptors, 1 thread as in xfeat_lk)"; \
	  $(BUILD_DIR)/dlvins bench extract --extractor xfeat --images ../shared/data/euroc_MH_01_easy_clip/mav0/cam0/data \
	    --frames 400 --max-keypoints 256 --no-descriptors --threads 1 --json build/bench/xfeat_extract.json; \
	  echo "== ALIKED-T16 keypoints on EuRoC cam0 (as in aliked_lk), 2 threads"; \
	  $(BUILD_DIR)/dlvins bench extract --extractor aliked --model aliked-t16 --images ../shared/data/euroc_MH_01_easy_clip/mav0/cam0/data \
	    --frames 100 --max-keypoints 256 --no-descriptors --threads 2 --json build/bench/aliked_t16_extract.json; \
	  echo "== SuperPoint fp32 (seeded weights of the official shapes; the official file cannot be had offline), 2 threads"; \
	  DLVINS_MODEL=superpoint DLVINS_STAGES_ONLY=1 $(BUILD_DIR)/bench/aliked_bench; \
	else echo "== skipping the XFeat benchmark: ../shared/data/euroc_MH_01_easy_clip not found"; fi
	@echo "== stereo VIO on the real EuRoC clip (400 frames); ATE with max-diff 0.05 s"
	$(BUILD_DIR)/dlvins run --dataset ../shared/data/euroc_MH_01_easy_clip --out build/bench/run_mh01_clip
	$(BUILD_DIR)/dlvins eval ate --gt ../shared/data/euroc_gt_tum/MH_01_easy.txt --est build/bench/run_mh01_clip/odometry.tum --max-diff 0.05
	@echo "== mono VIO on the real EuRoC clip"
	$(BUILD_DIR)/dlvins run --dataset ../shared/data/euroc_MH_01_easy_clip --mode mono --out build/bench/run_mh01_clip_mono
	$(BUILD_DIR)/dlvins eval ate --gt ../shared/data/euroc_gt_tum/MH_01_easy.txt --est build/bench/run_mh01_clip_mono/odometry.tum --max-diff 0.05
	@echo "== simulate: 60 s stereo sequence (1,200 stereo pairs), target < 60 s on 2 cores"
	/usr/bin/time -f "simulate wall %e s, peak RSS %M KiB" $(BUILD_DIR)/dlvins simulate --preset handheld --duration 60 --out build/bench/sim_handheld_60s
	@echo "== VIO on the simulated 60 s hand-held sequence, stereo then mono (targets: 0.5 % / 1 % of the path)"
	$(BUILD_DIR)/dlvins run --dataset build/bench/sim_handheld_60s --out build/bench/run_sim_stereo
	$(BUILD_DIR)/dlvins eval ate --gt build/bench/sim_handheld_60s/mav0/state_groundtruth_estimate0/data.csv --est build/bench/run_sim_stereo/odometry.tum
	$(BUILD_DIR)/dlvins run --dataset build/bench/sim_handheld_60s --mode mono --out build/bench/run_sim_mono
	$(BUILD_DIR)/dlvins eval ate --gt build/bench/sim_handheld_60s/mav0/state_groundtruth_estimate0/data.csv --est build/bench/run_sim_mono/odometry.tum
	@echo "== VIO on simulated 60 s sequences from real motion profiles (EuRoC, TUM-VI, KAIST VIO, UDel), stereo and mono"
	tools/sim_bench.sh $(BUILD_DIR) build/bench/sim
	@echo "== loop closure: pose graph (1,000 keyframes, target 50 ms), BoW query (1,000 keyframes, target 5 ms), VLAD query (1,000, target 1 ms), DINOv2 ViT-S/14 per keyframe"
	$(BUILD_DIR)/bench/pose_graph_bench
	$(BUILD_DIR)/bench/bow_bench
	$(BUILD_DIR)/bench/anyloc_bench
	@echo "== loop closure on the simulated loop preset (3 laps): odometry vs loop-closed ATE, true/false loops, bow and anyloc, stereo and mono"
	tools/loop_bench.sh $(BUILD_DIR) build/bench/loop
	@if [ -d ../shared/data/euroc_MH_01_easy_clip/mav0/cam0/data ]; then \
	  echo "== bag reading speed, 400-frame stereo bags of the real clip (frames/s; must be >= 10x the estimator's), ROS 1 then rosbag2"; \
	  $(BUILD_DIR)/bench/rosbag1_bench speed ../shared/data/euroc_MH_01_easy_clip/mav0 /var/tmp/dlvins_bench_bags && \
	  $(BUILD_DIR)/bench/rosbag2_bench speed ../shared/data/euroc_MH_01_easy_clip/mav0 /var/tmp/dlvins_bench_bags; \
	  rm -rf /var/tmp/dlvins_bench_bags; \
	else echo "== skipping the bag benchmarks: ../shared/data/euroc_MH_01_easy_clip not found"; fi
	@echo "== memory: peak RSS of sequential stereo runs on the clip and on simulated 600- and 6,000-frame sequences (target: ratio <= 1.10)"
	tools/memory_bench.sh $(BUILD_DIR) build/bench/memory

format:
	clang-format -i $$(git ls-files '*.cpp' '*.h')

clean:
	rm -rf build
