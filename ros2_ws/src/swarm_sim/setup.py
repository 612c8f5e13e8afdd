from pathlib import Path

from setuptools import find_packages, setup

package_name = 'swarm_sim'
here = Path(__file__).parent


def share_files(folder: str) -> list[tuple[str, list[str]]]:
    """Install every file under swarm_sim/<folder> to share/swarm_sim/<folder> as well."""
    base = here / package_name / folder
    out: dict[str, list[str]] = {}
    for path in sorted(base.rglob('*')):
        if path.is_file():
            rel = path.relative_to(here / package_name)
            out.setdefault(f'share/{package_name}/{rel.parent}', []).append(
                str(path.relative_to(here)))
    return sorted(out.items())


setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    package_data={package_name: ['scenarios/*.yaml', 'maps/*']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        *share_files('scenarios'),
        *share_files('maps'),
    ],
    install_requires=['setuptools'],
    zip_safe=False,
    maintainer='Swarm search maintainers',
    maintainer_email='maintainers@swarm-search.org',
    description='World simulator and command line for PSO-type swarm search.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'swarm = swarm_sim.cli:main',
            'world = swarm_sim.ros.world_node:main',
            'recorder = swarm_sim.ros.recorder_node:main',
        ],
    },
)
