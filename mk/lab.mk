# make lab: JupyterLab on the loopback interface only, with the project's kernel, opening the rating
# notebook (thesis 6-1-2 human-expert sessions).
#   LAB_PORT=8888   a fixed port (default: a free one)
#   JUPYTER_TOKEN   the access token (default: a fresh random one, printed with the URL)
#   LAB_ROOT        the folder JupyterLab serves (default: the repository)
#   LAB_NOTEBOOK    the notebook to open, relative to LAB_ROOT (default: the rating notebook)
#   LAB_ARGS        extra JupyterLab options
# As root (CI containers) JupyterLab needs --allow-root; without a display no browser is started.
# JUPYTER_PATH puts the virtual environment's kernelspec ("python3", the sarl kernel) first, ahead of any
# user-level kernel of the same name. The application settings folder mk/lab-settings holds overrides.json:
# no news fetching and no update check, so no notification toast covers the rating window's buttons.
# mk/lab_config.py makes JupyterLab save the committed notebooks (notebooks/*.ipynb) without outputs
# (sarl_lib/rating/lab_save.py), so rating in JupyterLab leaves the working tree clean.
LAB_ROOT ?= $(CURDIR)
LAB_NOTEBOOK ?= notebooks/rating.ipynb
LAB_ARGS ?=
LAB_ALLOW_ROOT = $(if $(filter 0,$(shell id -u)),--allow-root,)
LAB_NO_BROWSER = $(if $(DISPLAY)$(WAYLAND_DISPLAY),,--no-browser)

lab: $(STAMP)
	@port="$${LAB_PORT:-$$($(PY) -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')}"; \
	token="$${JUPYTER_TOKEN:-$$($(PY) -c 'import secrets; print(secrets.token_hex(24))')}"; \
	echo "make lab: open http://127.0.0.1:$$port/lab/tree/$(LAB_NOTEBOOK)?token=$$token"; \
	cd "$(LAB_ROOT)" && JUPYTER_TOKEN="$$token" \
	JUPYTER_PATH="$(CURDIR)/$(VENV)/share/jupyter$${JUPYTER_PATH:+:$$JUPYTER_PATH}" \
	exec "$(CURDIR)/$(VENV)/bin/jupyter" lab --ServerApp.ip=127.0.0.1 --ServerApp.port="$$port" \
	    --ServerApp.port_retries=0 --ServerApp.root_dir="$(LAB_ROOT)" $(LAB_ALLOW_ROOT) $(LAB_NO_BROWSER) \
	    --LabApp.app_settings_dir="$(CURDIR)/mk/lab-settings" --config="$(CURDIR)/mk/lab_config.py" \
	    $(LAB_ARGS) $(LAB_NOTEBOOK)
