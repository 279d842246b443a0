<?xml version="1.0" encoding="UTF-8"?>
<!-- A hand-written third-party FMU for pysweep's tests (not made by pysweep's builder):
     the autonomous Van der Pol oscillator  x0' = x1,  x1' = mu (1 - x0^2) x1 - x0.
     Co-simulation steps with fixed-step forward Euler (h = 0.01), deliberately crude;
     Model Exchange leaves the integration to the importer. -->
<fmiModelDescription
  fmiVersion="2.0"
  modelName="VanDerPol"
  guid="{5d1a3e1c-8f0b-4c8e-9a51-vdp-foreign-0001}"
  description="Van der Pol oscillator (hand-written FMI 2.0 FMU, forward Euler co-simulation)"
  generationTool="handwritten-c vanderpol_fmu 1.0"
  variableNamingConvention="flat"
  numberOfEventIndicators="0">

  <ModelExchange modelIdentifier="vanderpol" canGetAndSetFMUstate="true" canSerializeFMUstate="true"
                 completedIntegratorStepNotNeeded="true"/>

  <CoSimulation modelIdentifier="vanderpol" canHandleVariableCommunicationStepSize="true"
                canGetAndSetFMUstate="true" canSerializeFMUstate="true"/>

  <DefaultExperiment startTime="0" stopTime="20" stepSize="0.01"/>

  <ModelVariables>
    <!-- 1 -->
    <ScalarVariable name="time" valueReference="0" causality="independent" variability="continuous">
      <Real/>
    </ScalarVariable>
    <!-- 2 -->
    <ScalarVariable name="x0" valueReference="1" causality="output" variability="continuous" initial="exact"
                    description="position">
      <Real start="2"/>
    </ScalarVariable>
    <!-- 3 -->
    <ScalarVariable name="der(x0)" valueReference="2" causality="local" variability="continuous">
      <Real derivative="2"/>
    </ScalarVariable>
    <!-- 4 -->
    <ScalarVariable name="x1" valueReference="3" causality="output" variability="continuous" initial="exact"
                    description="velocity">
      <Real start="0"/>
    </ScalarVariable>
    <!-- 5 -->
    <ScalarVariable name="der(x1)" valueReference="4" causality="local" variability="continuous">
      <Real derivative="4"/>
    </ScalarVariable>
    <!-- 6 -->
    <ScalarVariable name="mu" valueReference="5" causality="parameter" variability="fixed" initial="exact"
                    description="nonlinear damping">
      <Real start="1"/>
    </ScalarVariable>
  </ModelVariables>

  <ModelStructure>
    <Outputs>
      <Unknown index="2"/>
      <Unknown index="4"/>
    </Outputs>
    <Derivatives>
      <Unknown index="3" dependencies="4"/>
      <Unknown index="5" dependencies="2 4 6"/>
    </Derivatives>
    <InitialUnknowns>
      <Unknown index="3" dependencies="4"/>
      <Unknown index="5" dependencies="2 4 6"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
