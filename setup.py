"""Packaging for wheelrail_ros (ament_python; also installable with plain pip)."""

import os
from glob import glob

from setuptools import find_packages, setup
from setuptools.dist import Distribution

package_name = 'wheelrail_ros'

# A plain `pip install .` pulls in everything, the ROS 2 Jazzy wheels from PyPI
# included. A sourced ROS 2 installation sets ROS_DISTRO: there the dependencies
# are package.xml's (rosdep installs them), the PyPI ROS wheels would shadow the
# real rclpy, and colcon's entry-point wrappers check every install_requires at
# start-up, so a pip-only package (fmpy, needed only to build FMUs) would stop
# the node from starting: require nothing from pip there.
if os.environ.get('ROS_DISTRO'):
    install_requires = []
else:
    install_requires = [
        'numpy',
        'scipy',
        'pyyaml',
        'matplotlib',
        'tqdm',
        'threadpoolctl',
        'numba',
        'fmpy',
        'dask[distributed]',  # wheelrail sweep
        'pyarrow',  # wheelrail sweep: results.parquet
        'ros-jazzy-rclpy[fastrtps]',
        'ros-jazzy-common-interfaces',
    ]

# setuptools has no install_data of its own (it reuses distutils'); ask it for
# the class instead of importing distutils, which Python 3.12 dropped.
install_data = Distribution().get_command_class('install_data')


class InstallDataExecutable(install_data):
    """Install data files, making everything under ``lib/<package>`` executable.

    The launcher's exec bit would otherwise depend on the mode of the source
    file (lost e.g. in some archive downloads or non-POSIX checkouts).
    """

    def run(self):
        """Install the data files, then set the exec bits."""
        super().run()
        lib_dir = os.path.join(self.install_dir, 'lib', package_name)
        for path in self.get_outputs():
            if os.path.dirname(os.path.abspath(path)) == os.path.abspath(lib_dir):
                os.chmod(path, os.stat(path).st_mode | 0o755)


setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'test.*']),
    package_data={package_name + '.model': ['presets/*.yaml', 'spectra/*.csv']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/launch', glob('launch/*.launch.py')),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
        # The FMUs' C sources and templates, compiled by `wheelrail fmu`
        # (wheelrail_ros/fmi/build.py): the common FMI glue in fmu/src, one folder a model.
        (
            'share/' + package_name + '/fmu/src',
            glob('fmu/src/*.c') + glob('fmu/src/*.h'),
        ),
        *(
            ('share/' + package_name + '/fmu/' + model, glob('fmu/' + model + '/*.c')
             + glob('fmu/' + model + '/*.in'))
            for model in ('track', 'vehicle', 'bogie')
        ),
        # `pip install .` puts console scripts in <prefix>/bin only, but
        # `ros2 run` looks in <prefix>/lib/<package>: this launcher fills that
        # gap. Under colcon (setup.cfg install_scripts) the console script is
        # written to the same path after the data files and replaces the
        # launcher; either one works there.
        ('lib/' + package_name, ['scripts/track_node', 'scripts/vehicle_node']),
    ],
    install_requires=install_requires,
    # libcosimpy: OSP libcosim, the second FMI importer of the tests (SSP archives);
    # hypothesis: property-based fuzzing of the excitation parser and profile reader
    extras_require={'test': ['pytest', 'ruff', 'libcosimpy', 'hypothesis']},
    python_requires='>=3.10',
    zip_safe=False,
    maintainer='wheelrail_ros developers',
    maintainer_email='wheelrail-ros@example.org',
    description=(
        "Wheel/rail vertical interaction on a discretely supported track "
        "(Mazilu 2007 Green's-function model) for co-simulation: ROS 2 node and FMU"
    ),
    license='Apache-2.0',
    cmdclass={'install_data': InstallDataExecutable},
    entry_points={
        'console_scripts': [
            'wheelrail = wheelrail_ros.cli:main',
            'track_node = wheelrail_ros.ros.track_node:main',
            'vehicle_node = wheelrail_ros.ros.vehicle_node:main',
        ],
    },
)
