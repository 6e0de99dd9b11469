"""JupyterLab's configuration under ``make lab`` (``--config``): committed notebooks are saved without outputs
(:mod:`sarl_lib.rating.lab_save`)."""

import warnings

from sarl_lib.rating import lab_save

# traitlets applies a class's config once per class of the manager's hierarchy, and jupyter_server warns
# when the second application "overrides" the hook with itself
warnings.filterwarnings("ignore", message="Overriding existing pre_save_hook")
c = get_config()  # noqa: F821 -- provided by traitlets when it loads this file
c.FileContentsManager.pre_save_hook = lab_save.strip_committed
