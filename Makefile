# SGE: `make run` sets up and runs a full mission; `make test` runs the test suite.
VENV ?= .venv
PY := $(VENV)/bin/python
SGE := $(VENV)/bin/sge
STAMP := $(VENV)/.sge-installed
# The compose plugin where there is one, else Debian's docker-compose 1.29 (both read the same files).
COMPOSE ?= $(shell docker compose version >/dev/null 2>&1 && echo "docker compose" || echo docker-compose)
WHEELHOUSE := deploy/wheelhouse

.DEFAULT_GOAL := help
.PHONY: help setup run launch test bench bench-exploration bench-lockstep bench-seg seg-weights certs lint \
	wheelhouse base-image image test-deploy up down

help: ## list the targets
	@awk 'BEGIN {FS = ":.*## "} /^[a-z-]+:.*## / {printf "  make %-18s %s\n", $$1, $$2}' $(MAKEFILE_LIST)

setup: $(STAMP) ## create the virtual environment (.venv) and install sge with its test tools

$(STAMP): pyproject.toml
	python3 -m venv $(VENV)
	$(VENV)/bin/pip install -e '.[test]'
	touch $@

run: setup ## set up, then run a full exploration mission (sge run)
	$(SGE) run

launch: setup ## run the service topology natively until Ctrl-C (sge launch)
	$(SGE) launch

test: setup ## run the test suite
	$(PY) -m pytest -q

bench: setup ## codec, simulator, sampler and planner benchmarks (results/bench/)
	$(SGE) bench codec
	$(SGE) bench sim
	$(SGE) bench sampler
	$(SGE) bench planner

bench-exploration: setup ## the exploration benchmark: the paper's tables in the simulator
	$(SGE) bench exploration

LOCKSTEP_SWEEP := --tables I --worlds campus mine indoor --seeds 3 --budget 600 --planners sge

bench-lockstep: setup ## lock-stepped Zenoh missions against in-memory ones, then beside a busy core (about 1 h)
	$(SGE) bench exploration $(LOCKSTEP_SWEEP) --out results/bench-lockstep
	$(SGE) bench exploration $(LOCKSTEP_SWEEP) --transport zenoh --rtf 16 --jobs 2 --out results/bench-lockstep --resume
	$(SGE) bench exploration $(LOCKSTEP_SWEEP) --transport zenoh --rtf 16 --jobs 2 --load 1 --out results/bench-lockstep-load

bench-seg: setup ## segmentation speed (eager against the service's paths) and sge seg eval of every world
	$(SGE) bench seg
	for w in box campus forest_trail mine indoor; do $(SGE) seg eval --world $$w --seeds 0-4 | tail -1; done

SEG_WEIGHTS := services/segmentation/weights/fast_scnn.pt

seg-weights: setup ## remake the committed segmentation weights: data set, then training (about 35 min on 2 cores)
	$(SGE) seg dataset --out results/seg/dataset
	$(SGE) seg train --steps 8000 --val-every 1000 --max-minutes 44 --weights $(SEG_WEIGHTS)

certs: ## a CA and certificates for the GPU box over mutual TLS, in deploy/tls (SGE_CERT_HOSTS: router names)
	bash deploy/certs.sh deploy/tls

lint: setup ## ruff check
	$(VENV)/bin/ruff check .

wheelhouse: setup $(WHEELHOUSE)/.complete ## the image's Python packages as wheels in deploy/wheelhouse (needs PyPI; copy it to an offline robot)

# Made again whenever pyproject.toml changes, so the image never misses a new dependency.
$(WHEELHOUSE)/.complete: pyproject.toml
	$(VENV)/bin/pip wheel -q --wheel-dir $(WHEELHOUSE) . 'setuptools>=77'
	rm -f $(WHEELHOUSE)/sge-*.whl
	touch $@

base-image: ## a base image from Debian's packages (sge-base:bookworm), for a machine with no image registry
	bash deploy/base-image.sh sge-base:bookworm

image: ## build sge:latest offline: wheels from deploy/wheelhouse, base pulled or made from Debian's packages
	$(MAKE) wheelhouse
	bash deploy/image.sh $(BASE_IMAGE)

test-deploy: setup ## build the image, run a mission in containers, swap a service mid-way, tear down (~10 min)
	bash deploy/dockerd.sh start
	$(MAKE) image
	SGE_COMPOSE="$(COMPOSE)" $(PY) -m pytest -q -s -p no:cacheprovider deploy/tests; rc=$$?; bash deploy/dockerd.sh stop; exit $$rc

up: ## start the core services with docker compose (build the image first: make image)
	$(COMPOSE) up -d

down: ## stop and remove the compose services (their state and results volumes stay)
	$(COMPOSE) down
