"""Install grasp_quality with setuptools, the ament_python way (colcon or pip)."""

from glob import glob
import os

from setuptools import find_packages
from setuptools import setup

package_name = 'grasp_quality'


def _files(directory):
    """List the regular files directly inside ``directory`` (none if it is missing)."""
    return sorted(path for path in glob(os.path.join(directory, '*')) if os.path.isfile(path))


setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'test.*']),
    package_data={package_name + '.ros': ['fastdds_localhost.xml']},
    data_files=[
        (destination, files) for destination, files in [
            ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
            ('share/' + package_name, ['package.xml']),
            ('share/' + package_name + '/msg_examples', _files('msg_examples')),
            ('share/' + package_name + '/config', _files('config')),
        ] if files
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='grasp_quality maintainers',
    maintainer_email='grasp-quality@example.com',
    description='Force-closure grasp analysis with the central-axis approach.',
    license='Apache-2.0',
    python_requires='>=3.10',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'grasp-quality = grasp_quality.cli:main',
            'grasp_quality_node = grasp_quality.ros.node_main:main',
        ],
    },
)
