# Two set-up-and-go targets: `make run` and `make test` (see README).
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

.PHONY: run test results controllability sweeps plans bench clean

$(PY):
	$(PYTHON) -m venv $(VENV)

$(STAMP): pyproject.toml | $(PY)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[test]'
	touch $(STAMP)

run: $(STAMP)
	$(VENV)/bin/rollerblader-ocp solve forward_gait

test: $(STAMP)
	$(VENV)/bin/ruff check .
	$(VENV)/bin/lint-imports
	$(PY) -m pytest -q

OCP_PROBLEMS := forward_gait rotary_gait sideways point_to_point forward_paper_cycle \
                fast_point_to_point keep_out

ROBOT_SIMULATIONS := snakeboard_drive snakeboard_quadrature sleigh_coast sleigh_rotor_spin roller_racer_swing \
                     roller_walker_skate trailer_stroke wheeled_skater_stroke three_skate_wave \
                     kinematic_snake_circle
ROBOT_PROBLEMS := snakeboard_forward roller_walker_forward trailer_forward roller_racer_forward \
                  wheeled_skater_forward three_skate_forward snakeboard_keep_out
# Steady periodic gaits, solved with --periods 4 (after ROBOT_PROBLEMS: their warm starts)
PERIODIC_PROBLEMS := periodic_forward periodic_rotary snakeboard_periodic wheeled_skater_periodic

results: $(STAMP)
	$(VENV)/bin/rollerblader-ocp simulate paper_forward
	$(VENV)/bin/rollerblader-ocp simulate paper_rotary
	for p in $(ROBOT_SIMULATIONS); do $(VENV)/bin/rollerblader-ocp simulate $$p || exit 1; done
	$(MAKE) controllability
	@failed=""; for p in $(OCP_PROBLEMS) $(ROBOT_PROBLEMS); do \
	  $(VENV)/bin/rollerblader-ocp solve $$p || failed="$$failed $$p"; done; \
	for p in $(PERIODIC_PROBLEMS); do \
	  $(VENV)/bin/rollerblader-ocp solve $$p --periods 4 || failed="$$failed $$p"; done; \
	$(VENV)/bin/rollerblader-ocp geometry --result results/forward_gait \
	  --result results/periodic_forward --result results/rotary_gait \
	  --result results/periodic_rotary > /dev/null || failed="$$failed geometry"; \
	$(VENV)/bin/rollerblader-ocp geometry --robot snakeboard \
	  --out results/geometry_snakeboard > /dev/null || failed="$$failed geometry_snakeboard"; \
	$(VENV)/bin/rollerblader-ocp geometry --robot kinematic_snake \
	  --out results/geometry_kinematic_snake > /dev/null || failed="$$failed geometry_kinematic_snake"; \
	if [ -n "$$failed" ]; then echo "not solved and verified:$$failed"; exit 1; fi

# One report, a section per robot: the paper's robot first, then each description.
controllability: $(STAMP)
	@tmp=$$(mktemp -d) && \
	$(VENV)/bin/rollerblader-ocp controllability --model full --degree 6 \
	  --shape 0,0.1,0,0.1 --shape=0.4,0.12,-0.4,0.12 --shape=0.3,0.11,-0.5,0.13 \
	  --out $$tmp/1.md > /dev/null && \
	$(VENV)/bin/rollerblader-ocp controllability --robot snakeboard --degree 6 \
	  --shape 0,0,0 --shape=0,0.3,-0.3 --out $$tmp/2.md > /dev/null && \
	$(VENV)/bin/rollerblader-ocp controllability --robot chaplygin_sleigh \
	  --out $$tmp/3.md > /dev/null && \
	$(VENV)/bin/rollerblader-ocp controllability --robot sleigh_rotor --degree 6 \
	  --out $$tmp/4.md > /dev/null && \
	$(VENV)/bin/rollerblader-ocp controllability --robot roller_racer --degree 8 \
	  --shape 0.3 --out $$tmp/5.md > /dev/null && \
	$(VENV)/bin/rollerblader-ocp controllability --robot roller_walker_4 --model kinematic \
	  --degree 3 --shape=0,0.15,0,0.15,0,0.15,0,0.15 \
	  --shape=0.1,0.15,-0.1,0.15,0.2,0.15,-0.2,0.15 --out $$tmp/6.md > /dev/null && \
	$(VENV)/bin/rollerblader-ocp controllability --robot three_skate --degree 4 \
	  --shape 0,0,0 --out $$tmp/7.md > /dev/null && \
	$(VENV)/bin/rollerblader-ocp controllability --robot trailer --degree 4 \
	  --shape=0.3,0.125,-0.3,0.125,0 --out $$tmp/8.md > /dev/null && \
	$(VENV)/bin/rollerblader-ocp controllability --robot wheeled_skater --degree 6 \
	  --shape 0,0.15 --out $$tmp/9.md > /dev/null && \
	$(VENV)/bin/rollerblader-ocp controllability --robot kinematic_snake --model kinematic \
	  --degree 3 --shape 0.5,0.5 --out $$tmp/10.md > /dev/null && \
	cat $$tmp/1.md $$tmp/2.md $$tmp/3.md $$tmp/4.md $$tmp/5.md $$tmp/6.md $$tmp/7.md \
	  $$tmp/8.md $$tmp/9.md $$tmp/10.md > results/controllability.md && \
	rm -r $$tmp

# Motion planning (docs/plan.md): the primitive libraries, then the named plans over them.
LIBRARIES := snakeboard rollerblader
PLANS := snakeboard_parallel_park snakeboard_u_turn snakeboard_slalom snakeboard_corridor \
         rollerblader_parallel_park rollerblader_u_turn rollerblader_slalom rollerblader_corridor

plans: $(STAMP)
	for l in $(LIBRARIES); do $(VENV)/bin/rollerblader-ocp library $$l || exit 1; done
	for p in $(PLANS); do $(VENV)/bin/rollerblader-ocp plan $$p --force || exit 1; done

sweeps: $(STAMP)
	$(VENV)/bin/rollerblader-ocp sweep stride_period --force
	$(VENV)/bin/rollerblader-ocp sweep friction --force

bench: $(STAMP)
	$(PY) -m pip install --quiet -e '.[bench]'
	$(PY) benchmarks/forward_gait.py --rockit-expand

clean:
	rm -rf $(VENV) build *.egg-info .pytest_cache
