# Two entry points, each doing its own set-up on a fresh machine:
#   make demo   - EN 50318 validation, a short residual-TD3 training run and an evaluation report of
#                 passive / PID / feedforward / shipped pretrained / demo-trained controllers
#                 (runs/demo/report.md + PNG)
#   make test   - the test suite (EN 50318 acceptance included)
VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

$(STAMP): pyproject.toml
	python3 -m venv $(VENV)
	$(VENV)/bin/pip install -q --upgrade pip
	# torch first, pinned to the CPU build on this machine's disk, so nothing pulls a CUDA build
	$(VENV)/bin/pip install -q torch==2.13.0
	# test + the optional extras, so their tests run (train: rich, tensorboard; zoo: rl-zoo3; ray; video: moviepy)
	$(VENV)/bin/pip install -q -e '.[test,train,zoo,ray,video]'
	touch $(STAMP)

.PHONY: setup demo test bench clean
setup: $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/cpvt validate en50318 --out runs/demo --overwrite
	$(VENV)/bin/cpvt train --config td3_residual_activepantograph --timesteps 4000 --out runs/demo/train --overwrite
	$(PY) -m cpvt_train.report --out runs/demo --model runs/demo/train/model.zip --speeds 250,300

test: $(STAMP)
	$(PY) -m pytest -q -n 2   # pytest-xdist (the test extra): two workers, this box's two cores

bench: $(STAMP)
	$(PY) benchmarks/bench_step.py

clean:
	rm -rf runs .pytest_cache
