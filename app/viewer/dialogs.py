"""Native file dialogs (imgui-bundle's portable-file-dialogs), non-blocking: a dialog is opened by a panel or
menu, kept in the :class:`~splatview.app.viewer.runtime.ViewRuntime`, and polled once per frame; its result
goes to the commands (open the files, save the layer it was opened for)."""
from __future__ import annotations

from pathlib import Path

from . import commands

_NO_BACKEND = "type a path in the Scene panel's path field"


def open_file_dialog(state, view) -> None:
    """Open the multi-select open-file dialog (no backend, such as zenity or kdialog: say so in the Log).

    Parameters
    ----------
    state : AppState
        The viewer's model.
    view : ViewRuntime
        The window's runtime.
    """
    from splatview.algorithms import io
    try:
        from imgui_bundle import portable_file_dialogs as pfd
        pats = " ".join("*" + e for e in io.readable_extensions())
        view.open_dialog = pfd.open_file("Open datasets", str(Path.cwd()), ["Datasets", pats, "All files", "*"],
                                         pfd.opt.multiselect)
    except Exception as exc:  # noqa: BLE001 - no dialog backend (zenity/kdialog) on this machine
        state.error(f"file dialog unavailable ({exc}): {_NO_BACKEND}")


def save_file_dialog(state, view, index: int) -> None:
    """Open the save dialog for layer ``index`` (remembered by uid: layers may move while it is open).

    Parameters
    ----------
    state : AppState
        The viewer's model.
    view : ViewRuntime
        The window's runtime.
    index : int
        Layer index.
    """
    from splatview.algorithms import io
    try:
        from imgui_bundle import portable_file_dialogs as pfd
        ly = state.layers[index]
        pats = " ".join("*" + e for e in io.writable_extensions())
        default = str(Path.cwd() / (Path(ly.name).stem + (".ply" if ".ply" in io.writable_extensions() else "")))
        view.save_dialog = pfd.save_file("Save layer", default, ["Datasets", pats], pfd.opt.none)
        view.save_layer_uid = ly.uid
    except Exception as exc:  # noqa: BLE001 - no dialog backend (zenity/kdialog): typed paths still work
        state.error(f"file dialog unavailable ({exc}): {_NO_BACKEND}")


def poll_dialogs(state, view) -> None:
    """Non-blocking, once per frame: a ready dialog's result opens its files or saves its layer.

    Parameters
    ----------
    state : AppState
        The viewer's model.
    view : ViewRuntime
        The window's runtime.
    """
    if view.open_dialog is not None:
        try:
            if view.open_dialog.ready(0):
                files = list(view.open_dialog.result())
                view.open_dialog = None
                if files:
                    commands.open_files(state, files)
        except Exception as exc:  # noqa: BLE001 - a broken dialog backend is reported, the viewer goes on
            view.open_dialog = None
            state.error(f"open dialog failed: {exc}")
    if view.save_dialog is not None:
        try:
            if view.save_dialog.ready(0):
                path = view.save_dialog.result()
                view.save_dialog = None
                if path:
                    idx = state.layer_index(view.save_layer_uid)
                    if idx is None:
                        state.error("save: the layer was deleted while the dialog was open")
                    else:
                        commands.save_layer(state, idx, path)
        except Exception as exc:  # noqa: BLE001 - a broken dialog backend is reported, the viewer goes on
            view.save_dialog = None
            state.error(f"save dialog failed: {exc}")
