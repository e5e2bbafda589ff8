"""What ``progress=`` means for a long call: ``True`` shows a tqdm bar when tqdm is installed
(else lines on stderr), ``False``/``None`` nothing, a callable receives the updates itself."""

import sys


class Reporter:
    """Turns a call's updates into the display ``progress`` asks for; a context manager."""

    def __init__(self, progress, desc):
        self.callback = progress if callable(progress) else None
        self.bar = None
        self.show = progress is True
        if self.show:
            try:
                from tqdm.auto import tqdm
            except ImportError:
                tqdm = None
            if tqdm is not None:
                self.bar = tqdm(desc=desc, total=None, unit="step", leave=False)
        self.desc = desc

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        if self.bar is not None:
            self.bar.close()

    def line(self, text):
        """A log line (MoSh)."""
        if self.callback is not None:
            self.callback(text)
        elif self.bar is not None:
            self.bar.set_postfix_str(text, refresh=False)
            self.bar.update(1)
        elif self.show:
            print(f"{self.desc}: {text}", file=sys.stderr)

    def tick(self, stage, done, total):
        """An iteration of a solver stage (RGB-D fit)."""
        if self.callback is not None:
            self.callback(stage, done, total)
        elif self.bar is not None:
            if self.bar.desc != stage:
                self.bar.set_description_str(stage, refresh=False)
                self.bar.reset(total=total)
            self.bar.n = done
            self.bar.refresh()
        elif self.show and done == total:
            print(f"{self.desc}: {stage} done ({total} iterations)", file=sys.stderr)
