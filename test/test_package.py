"""Packaging checks: ament index, package.xml, the track_node executable."""

import os
import subprocess
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

REPO_ROOT = Path(__file__).resolve().parent.parent
PACKAGE = 'wheelrail_ros'
EXPECTED_EXEC_DEPENDS = {
    'rclpy',
    'std_msgs',
    'geometry_msgs',
    'diagnostic_msgs',
    'python3-numpy',
    'python3-scipy',
    'python3-yaml',
    'python3-matplotlib',
}

pytestmark = pytest.mark.skipif(
    not os.environ.get('AMENT_PREFIX_PATH'),
    reason='AMENT_PREFIX_PATH is unset (run through ./scripts/test.sh)',
)


@pytest.fixture(scope='module')
def prefix() -> Path:
    from ament_index_python.packages import get_package_prefix

    return Path(get_package_prefix(PACKAGE))


@pytest.fixture(scope='module')
def share() -> Path:
    from ament_index_python.packages import get_package_share_directory

    return Path(get_package_share_directory(PACKAGE))


def test_ament_index_resolves(prefix, share):
    assert prefix.is_dir()
    assert share == prefix / 'share' / PACKAGE
    assert (share / 'package.xml').is_file()


def test_package_xml(share):
    root = ET.parse(share / 'package.xml').getroot()
    assert root.tag == 'package'
    assert root.get('format') == '3'
    assert root.findtext('name') == PACKAGE
    exec_depends = {e.text for e in root.findall('exec_depend')}
    assert EXPECTED_EXEC_DEPENDS <= exec_depends
    assert root.findtext('export/build_type') == 'ament_python'


def _env_without_venv(prefix: Path) -> dict[str, str]:
    """Environment as if the venv were not activated."""
    env = {k: v for k, v in os.environ.items() if k not in ('VIRTUAL_ENV', 'PYTHONPATH')}
    bin_dir = str(prefix / 'bin')
    env['PATH'] = os.pathsep.join(
        p for p in env.get('PATH', '').split(os.pathsep) if p and p != bin_dir
    )
    return env


def test_track_node_executable(prefix, tmp_path):
    # `ros2 run wheelrail_ros track_node` runs this file; without the venv on PATH it
    # must still find its interpreter. A missing matrix file is a clean start-up error.
    exe = prefix / 'lib' / PACKAGE / 'track_node'
    assert exe.is_file()
    assert os.access(exe, os.X_OK)
    missing = tmp_path / 'missing.npz'
    proc = subprocess.run(
        [str(exe), '--ros-args', '-p', f'green_matrix_file:={missing}'],
        cwd=tmp_path,
        env=_env_without_venv(prefix),
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 1, proc.stderr
    assert f'track_node: error: Green matrix file {missing}: no such file' in proc.stderr


def test_installed_package_is_imported():
    import wheelrail_ros

    module_file = Path(wheelrail_ros.__file__).resolve()
    assert REPO_ROOT / PACKAGE not in module_file.parents
    assert 'site-packages' in module_file.parts


@pytest.mark.parametrize('ros_distro, expected', [(None, True), ('jazzy', False)])
def test_install_requires_depend_on_a_sourced_ros(ros_distro, expected, monkeypatch):
    # Plain pip: everything from PyPI, the ROS wheels included. A sourced ROS 2
    # (ROS_DISTRO set): nothing from pip; package.xml and rosdep provide it.
    import runpy

    import setuptools

    captured = {}
    monkeypatch.setattr(setuptools, 'setup', lambda **kw: captured.update(kw))
    if ros_distro is None:
        monkeypatch.delenv('ROS_DISTRO', raising=False)
    else:
        monkeypatch.setenv('ROS_DISTRO', ros_distro)
    monkeypatch.chdir(REPO_ROOT)
    runpy.run_path(str(REPO_ROOT / 'setup.py'), run_name='__main__')
    requires = captured['install_requires']
    assert ('ros-jazzy-rclpy[fastrtps]' in requires) is expected
    assert ('numpy' in requires) is expected
