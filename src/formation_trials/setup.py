from setuptools import find_packages, setup

package_name = 'formation_trials'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='Formation control project',
    maintainer_email='formation@example.org',
    description='Runs, records and analyses formation-control trials',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'trial = formation_trials.programs.run:main',
            'trial_container = formation_trials.container:main',
            'params = formation_trials.params:main',
            'lifecycle_manager = formation_trials.lifecycle_manager:main',
            'trial_recorder = formation_trials.recorder:main',
            'trial_markers = formation_trials.markers:main',
            'simulate = formation_trials.programs.simulate:main',
            'analyze = formation_trials.programs.analyze:main',
            'compare = formation_trials.programs.compare:main',
            'recover = formation_trials.programs.recover:main',
        ],
    },
)
