"""ament_python build of climb_planner (also installable with pip; see README).

Building the package also compiles its numba kernels into it (``_kernels``; see
``climb_planner/_jit.py``), as ``colcon build`` compiles a C++ package: the
first start then loads machine code instead of compiling for seconds. That
runs in a separate interpreter (this one's), outside pip's isolated build
environment, which hides numba; without numba there, the kernels are compiled
at the first start instead.
"""

import os
import subprocess
import sys

from setuptools import find_packages, setup
from setuptools.command.build_py import build_py
from setuptools.command.develop import develop

package_name = 'climb_planner'
HERE = os.path.dirname(os.path.abspath(__file__))


def compile_kernels(parent):
    """Compile the kernels of the package in ``parent``/climb_planner into its ``_kernels``."""
    env = dict(os.environ, CLIMB_PLANNER_BUILD_KERNELS='1')
    paths = [path for path in env.pop('PYTHONPATH', '').split(os.pathsep) if path]
    kept = [path for path in paths if 'pip-build-env-' not in path]
    if kept != paths:                   # pip's isolation: back to the installed packages
        env.pop('PYTHONNOUSERSITE', None)
    env['PYTHONPATH'] = os.pathsep.join([parent] + kept)
    print(f'compiling the kernels of {os.path.join(parent, package_name)}', flush=True)
    done = subprocess.run([sys.executable, '-m', 'climb_planner.precompile'], cwd=parent, env=env)
    if done.returncode != 0:
        print(f'the kernels were not compiled (exit {done.returncode}): '
              'the first start compiles them', flush=True)


class BuildPyWithKernels(build_py):
    """``build_py``, then the kernels compiled into the built package."""

    def run(self):
        super().run()
        compile_kernels(HERE if getattr(self, 'editable_mode', False) else self.build_lib)


class DevelopWithKernels(develop):
    """``develop`` (an editable install, ``colcon build --symlink-install``), then the kernels."""

    def run(self):
        super().run()
        if not self.uninstall:
            compile_kernels(HERE)


setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'benchmarks']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml', 'LICENSE']),
        ('share/' + package_name + '/config', ['config/climb_planner.yaml']),
        ('share/' + package_name + '/launch', ['launch/climb_planner.launch.py']),
    ],
    # Dependencies come from package.xml (rosdep / colcon) or from
    # requirements.txt (pip): setup.py pulls nothing from PyPI.
    install_requires=['setuptools'],
    # What `colcon test` looks for to run the suite with pytest (not installed by pip).
    extras_require={'test': ['pytest']},
    cmdclass={'build_py': BuildPyWithKernels, 'develop': DevelopWithKernels},
    zip_safe=False,
    maintainer='climb_planner developers',
    maintainer_email='dev@climb-planner.local',
    description='Aircraft climb planner (Botelho sweep + Newton) as a ROS 2 service',
    license='Apache-2.0',
    python_requires='>=3.10',
    entry_points={
        'console_scripts': [
            'climb_planner = climb_planner.cli:main',
            'climb_planner_node = climb_planner.ros.entry:node',
            'climb_planner_lifecycle_node = climb_planner.ros.entry:lifecycle_node',
        ],
    },
)
